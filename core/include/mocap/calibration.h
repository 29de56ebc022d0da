// Calibration files that hold a whole rig, as the field's tools write them:
//   - Qualisys QTM's XML export (.qca.txt): per <camera serial="...">, a <transform> (the
//     camera's centre x, y, z in mm and a rotation r11..r33 whose rows are the camera's axes
//     in the world, with y and z pointing up and backwards: OpenCV's R = diag(1, -1, -1) r),
//     an <intrinsic> in sub-pixels (64 per pixel: focalLengthU/V, centerPointU/V, relative to
//     the sensor, less <fov_video>'s left/top) and distortion terms radialDistortion1..3,
//     tangentalDistortion1..2 (OpenCV's k1, k2, k3, p1, p2 of normalised coordinates), and
//     <fov_video> left..right, top..bottom (the image: right - left + 1 pixels wide).
//   - Pose2Sim's and anipose's Calib.toml: a table per camera with name, size [w, h], matrix
//     (3x3, pixels), distortions (OpenCV's 4, 5, 8, 12 or 14 terms, or with fisheye = true
//     cv::fisheye's 4), rotation (a Rodrigues vector) and translation (metres), world to
//     camera; [metadata] is ignored.
//   - EasyMocap's intri.yml + extri.yml (OpenCV FileStorage): names (the cameras), and per
//     camera K_<name> (3x3), dist_<name> (OpenCV's terms), optionally W_<name>, H_<name>; and
//     in extri.yml Rot_<name> (3x3) or R_<name> (Rodrigues) and T_<name> (metres), world to
//     camera. Either file may be named; the other is found beside it (intri <-> extri).
// Each is recognised by its content, whatever the file is called.
#pragma once

#include "mocap/camera.h"

#include <filesystem>
#include <string>
#include <vector>

namespace mocap {

/// True when `file` is a multi-camera calibration this header reads (by content).
bool is_rig_calibration(const std::filesystem::path& file);

/// Every camera in the file, in its order, each named as the file names it. Errors name the
/// file, the camera and the value at fault.
std::vector<Camera> read_rig_calibration(const std::filesystem::path& file);

/// The camera called `name` in the file; an error lists the names it has when none matches.
Camera read_rig_camera(const std::filesystem::path& file, const std::string& name);

/// EasyMocap's pair of files (see above), cameras in the order of intri.yml's names.
std::vector<Camera> read_easymocap_calibration(const std::filesystem::path& intri, const std::filesystem::path& extri);

/// Writes the cameras as a Pose2Sim Calib.toml (atomically): [cam_1], [cam_2], ...
void write_pose2sim_calibration(const std::vector<Camera>& cameras, const std::filesystem::path& file);

}  // namespace mocap
