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
  std::filesystem::path calibration;           // the file the camera was read from
  std::string calibration_camera;              // its camera in a rig's calibration file, where not `name`
  std::filesystem::path extrinsics;            // the pose's own file, when `calibration` holds intrinsics only
  double cal_unit_scale = 0.001;               // metres per length unit of a .cal calibration
  bool size_given = false;                     // the image size is stated beside the calibration (not in it)
  std::optional<std::string> images;           // printf-style pattern of image files ("images/C1/%04d.png")
  std::optional<std::string> masks;            // same for foreground masks
  std::optional<std::filesystem::path> video;  // a video file instead of `images` (mocap/pipeline/video.h)
  int frame_offset = 0;                        // the video's frame that is the dataset's frame 0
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
  int first_frame = 0;  // the index that the file patterns number the first frame by
  std::vector<DatasetCamera> cameras;
  Eigen::Vector3d volume_min = Eigen::Vector3d::Zero(), volume_max = Eigen::Vector3d::Zero();
  double voxel_size = 0.02;
  std::vector<DatasetOccluder> occluders;
  std::optional<std::filesystem::path> body;  // a body file with the subject's proportions (a hint for trackers)
  std::optional<std::filesystem::path> initial_pose;  // CSV: a header of DoF names, one row (degrees, metres)
  std::optional<std::filesystem::path> joints;        // CSV: frame, then <joint>_x/_y/_z in mm for the 15 joints
  std::optional<std::filesystem::path> angles;        // CSV: frame, then body DoFs (degrees, metres)

  std::optional<std::filesystem::path> body_shape;  // bodytrack's BodyShapeParameters.txt (mocap/bodytrack.h)

  /// Reads and checks dir/dataset.toml (calibrations are read and matched to image sizes). A
  /// folder without dataset.toml in PARSEC bodytrack's layout is read by read_bodytrack().
  static Dataset load(const std::filesystem::path& dir);
  /// Writes dir/dataset.toml (atomically) that load() reads back as this dataset: every path
  /// relative to `dir` where it lies inside it, every string escaped. `comment` (lines without
  /// '#') heads the file. The calibration, image, mask and ground-truth files themselves are
  /// the caller's.
  void save(const std::filesystem::path& dir, const std::string& comment = {}) const;

  /// The cameras' models alone, in the dataset's order.
  std::vector<Camera> camera_models() const;

  /// The file of camera c's frame f (0-based) for a pattern; empty if the camera has none.
  std::filesystem::path image_path(int camera, int frame) const;
  std::filesystem::path mask_path(int camera, int frame) const;
};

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
void write_poses_csv(const std::filesystem::path& file, const BodyModel& body,
                     const std::vector<Eigen::VectorXd>& poses);

}  // namespace mocap
