// mocap's dataset format (docs/dataset-format.md): a folder with a dataset.toml describing the
// cameras, the per-camera image and mask sequences, background frames, the capture volume,
// static occluders, an optional initial pose and optional ground truth. The reader checks all
// of it up front and names the file, line and key of every problem.
#pragma once

#include "mocap/body_model.h"
#include "mocap/camera.h"

#include <Eigen/Core>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace mocap {

struct DatasetCamera {
  Camera camera;
  std::optional<std::string> images;  // printf-style pattern of image files ("images/C1/%04d.png")
  std::optional<std::string> masks;   // same for foreground masks
  std::vector<std::filesystem::path> background;
};

struct DatasetOccluder {
  std::filesystem::path mesh;
  double unit_scale = 1.0;
};

struct Dataset {
  std::filesystem::path dir;
  std::string name;
  double fps = 25;
  int frames = 0;
  int first_frame = 0;          // the index that the file patterns number the first frame by
  std::vector<DatasetCamera> cameras;
  Eigen::Vector3d volume_min = Eigen::Vector3d::Zero(), volume_max = Eigen::Vector3d::Zero();
  double voxel_size = 0.02;
  std::vector<DatasetOccluder> occluders;
  std::optional<std::filesystem::path> body;          // a body file with the subject's proportions (a hint for trackers)
  std::optional<std::filesystem::path> initial_pose;  // CSV: a header of DoF names, one row (degrees, metres)
  std::optional<std::filesystem::path> joints;        // CSV: frame, then <joint>_x/_y/_z in mm for the 15 joints
  std::optional<std::filesystem::path> angles;        // CSV: frame, then body DoFs (degrees, metres)

  std::string layout = "mocap";     // "mocap" (dataset.toml) or "bodytrack"
  std::optional<std::filesystem::path> body_shape;  // bodytrack's BodyShapeParameters.txt

  /// Reads and checks dir/dataset.toml (calibrations are read and matched to image sizes). A
  /// folder without dataset.toml in PARSEC bodytrack's layout is read by load_bodytrack().
  static Dataset load(const std::filesystem::path& dir);
  /// PARSEC bodytrack's layout (docs/dataset-format.md): CAM<c>/image%04d.bmp images,
  /// FG<c>/image%04d.bmp masks, CALIB/Camera<c>.cal (Bouguet, millimetres), cameras counted
  /// from 1 while CALIB/Camera<c>.cal exists; frames = the images of camera 1. The volume is
  /// the floor between the cameras, 0.5 m in from them, up to 2.1 m.
  static Dataset load_bodytrack(const std::filesystem::path& dir);

  /// The file of camera c's frame f (0-based) for a pattern; empty if the camera has none.
  std::filesystem::path image_path(int camera, int frame) const;
  std::filesystem::path mask_path(int camera, int frame) const;
};

/// The proportions that bodytrack's BodyShapeParameters.txt gives (its 18 lengths, mm),
/// applied to the links and joints of mocap's default body by name: torso, hips' width, thighs,
/// shins, shoulders' width, upper arms, forearms, head (left and right averaged). Errors name
/// the file and the line.
BodyScales bodytrack_body_scales(const std::filesystem::path& shape_file, const BodyModel& body);
/// `body` with those proportions and, as bodytrack models every part as a frustum,
/// flat-ended super-ellipsoids (e1 = 0.4) that resemble them.
BodyModel bodytrack_body(const std::filesystem::path& shape_file, const BodyModel& body);

/// Writes the file name for frame `index` of a printf-style pattern with one integer field.
std::string frame_file(const std::string& pattern, int index);

/// Ground-truth joints (metres inside mocap): frames x 15, from the CSV format above.
std::vector<JointPositions> read_joints_csv(const std::filesystem::path& file, int expected_frames = -1);
/// Writes joints in the same format (mm), atomically.
void write_joints_csv(const std::filesystem::path& file, const std::vector<JointPositions>& joints);

/// Body-model states per row: a header naming DoFs (any order, all required), values in
/// degrees for rotations and metres for translations.
std::vector<Eigen::VectorXd> read_poses_csv(const std::filesystem::path& file, const BodyModel& body,
                                            int expected_rows = -1);
void write_poses_csv(const std::filesystem::path& file, const BodyModel& body, const std::vector<Eigen::VectorXd>& poses);

}  // namespace mocap
