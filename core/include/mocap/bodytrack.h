// PARSEC bodytrack's dataset layout and body shape file (docs/dataset-format.md), read into
// mocap's own types: the folder as a Dataset, the shape file as a body's proportions.
#pragma once

#include "mocap/body_model.h"
#include "mocap/dataset.h"

#include <filesystem>

namespace mocap {

/// PARSEC bodytrack's layout: CAM<c>/image%04d.bmp images, FG<c>/image%04d.bmp masks,
/// CALIB/Camera<c>.cal (Bouguet, millimetres), cameras counted from 1 while
/// CALIB/Camera<c>.cal exists; frames = the images of camera 1. The volume is the floor
/// between the cameras, 0.5 m in from them, up to 2.1 m. BodyShapeParameters.txt, when
/// present, becomes the dataset's body_shape. Dataset::load() calls it for such a folder.
Dataset read_bodytrack(const std::filesystem::path& dir);

/// The proportions that bodytrack's BodyShapeParameters.txt gives (its 18 lengths, mm),
/// applied to the links and joints of mocap's default body by name: torso, hips' width, thighs,
/// shins, shoulders' width, upper arms, forearms, head (left and right averaged). Errors name
/// the file and the line.
BodyScales bodytrack_body_scales(const std::filesystem::path& shape_file, const BodyModel& body);
/// `body` with those proportions and, as bodytrack models every part as a frustum,
/// flat-ended super-ellipsoids (e1 = 0.4) that resemble them.
BodyModel bodytrack_body(const std::filesystem::path& shape_file, const BodyModel& body);

}  // namespace mocap
