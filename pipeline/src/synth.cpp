#include "mocap/pipeline/synth.h"

#include "mocap/pipeline/outputs.h"
#include "mocap/pipeline/progress.h"
#include "mocap/pipeline/scene.h"
#include "mocap/pipeline/tool_main.h"
#include "mocap/atomic_file.h"
#include "mocap/bvh.h"
#include "mocap/config.h"
#include "mocap/dataset.h"
#include "mocap/error.h"
#include "mocap/retarget.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <chrono>
#include <cmath>

namespace mocap::pipeline {

namespace {

double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

SynthOptions SynthOptions::from_config(const Config& c) {
  SynthOptions o;
  const Config s = c.table("synth");
  if (s.has("bvh")) o.bvh = s.require_path("bvh");
  o.demo = s.get<bool>("demo", false);
  if (s.has("out")) o.out = s.require_path("out");
  o.frames = int(s.get_in_range("frames", std::int64_t(0), 0, 1'000'000));
  o.first = int(s.get_in_range("first", std::int64_t(0), 0, 1'000'000));
  o.bvh_fps = s.get_in_range("bvh_fps", 0.0, 0.0, 10'000.0);
  o.unit_scale = s.get_in_range("unit_scale", o.unit_scale, 1e-6, 1e3);
  o.fps = s.get_in_range("fps", 0.0, 0.0, 10'000.0);
  if (s.has("rig")) o.rig = s.require_path("rig");
  if (s.has("body")) o.body_file = s.require_path("body");
  o.seed = std::uint64_t(s.get_in_range("seed", std::int64_t(1), 0, std::numeric_limits<std::int64_t>::max()));
  o.variation = s.get_in_range("variation", o.variation, 0.0, 0.5);
  o.render.noise_sigma = s.get_in_range("sensor_noise", o.render.noise_sigma, 0.0, 100.0);
  o.images = s.get<bool>("images", true);
  o.background_frames = int(s.get_in_range("background_frames", std::int64_t(o.background_frames), 0, 1000));
  o.voxel_size = s.get_in_range("voxel_size", o.voxel_size, 0.002, 0.2);
  if (c.has("noise")) o.noise = MaskNoise::from_config(c.table("noise"));
  return o;
}

void SynthOptions::validate() const {
  if (demo == !bvh.empty()) throw Error("mocap-synth: give either a BVH file (--bvh) or --demo");
  if (out.empty()) throw Error("mocap-synth: no output folder (--out)");
  if (!bvh.empty() && !std::filesystem::is_regular_file(bvh))
    throw Error(fmt::format("{}: no such BVH file", bvh.string()));
  noise.validate();
}

std::vector<Camera> load_rig(const std::filesystem::path& path) {
  if (std::filesystem::is_directory(path)) {
    std::vector<Camera> cams;
    for (const auto& dc : Dataset::load(path).cameras) cams.push_back(dc.camera);
    return cams;
  }
  const Config c = Config::load(path);
  std::vector<Camera> cams;
  for (const Config& cc : c.tables("camera")) {
    const std::string name = cc.require<std::string>("name");
    Camera cam;
    if (cc.has("calibration")) {
      cam = read_camera(cc.require_path("calibration"));
      const auto size = cc.get<std::vector<double>>("size", {double(cam.width), double(cam.height)});
      if (size.size() != 2 || !(size[0] >= 1 && size[1] >= 1) || size[0] != std::floor(size[0]) ||
          size[1] != std::floor(size[1]))
        cc.fail("size", "expected [width, height] in whole pixels");
      cam.width = int(size[0]);
      cam.height = int(size[1]);
    } else {
      const auto size = cc.require<std::vector<double>>("size");
      if (size.size() != 2 || !(size[0] >= 16 && size[1] >= 16 && size[0] <= 16384 && size[1] <= 16384) ||
          size[0] != std::floor(size[0]) || size[1] != std::floor(size[1]))
        cc.fail("size", "expected [width, height], each 16 to 16384 whole pixels");
      const Eigen::Vector3d at = cc.require<Eigen::Vector3d>("position"),
                            target = cc.require<Eigen::Vector3d>("target");
      if ((at - target).norm() < 1e-6) cc.fail("target", "the camera must look away from its own position");
      if (!cc.has("focal")) cc.fail("focal", "give the focal length in pixels");
      const double f = cc.get_in_range("focal", 1.0, 1.0, 1e6);
      cam = look_at(name, at, target, f, int(size[0]), int(size[1]));
      const auto k = cc.get<std::vector<double>>("distortion", {0, 0, 0, 0, 0});
      if (k.size() != 5) cc.fail("distortion", "expected five coefficients [k1, k2, p1, p2, k3]");
      for (std::size_t i = 0; i < 5; ++i) cam.kc[i] = k[i];
    }
    cam.name = name;
    cam.validate(cc.where("name"));
    cams.push_back(cam);
  }
  if (cams.empty()) c.fail("camera", "a rig needs at least one [[camera]]");
  c.check_unused();
  return cams;
}

SynthSummary make_dataset(const SynthOptions& o, const std::function<void(int, int)>& progress) {
  o.validate();
  SynthSummary sum;
  const auto t_start = std::chrono::steady_clock::now();
  const std::filesystem::path body_file = o.body_file.empty() ? config_dir() / "body" / "default.toml" : o.body_file;
  const BodyModel model = BodyModel::load(body_file);

  // The motion: angles of the fitted body per frame, and the ground-truth joints.
  BodyModel fitted = model;
  std::vector<Eigen::VectorXd> poses;
  std::vector<JointPositions> joints;
  double fps = 25;
  if (o.demo) {
    const int n = o.frames > 0 ? o.frames : 100;
    fps = o.fps > 0 ? o.fps : 25.0;
    for (int f = 0; f < n; ++f) {
      poses.push_back(walking_motion(model, f, fps));
      joints.push_back(model.joint_positions(poses.back()));
    }
    sum.source = "built-in walk";
  } else {
    BvhReadOptions ro;
    ro.unit_scale = o.unit_scale;
    if (o.bvh_fps > 0) ro.frame_time = 1.0 / o.bvh_fps;
    const BvhMotion motion = read_bvh(o.bvh, ro);
    const double src_fps = 1.0 / motion.frame_time;
    const int step = o.fps > 0 ? std::max(1, int(std::lround(src_fps / o.fps))) : 1;
    fps = src_fps / step;
    if (o.first >= motion.frames())
      throw Error(fmt::format("{}: first frame {} is past its {} frames", o.bvh.string(), o.first, motion.frames()));
    BvhMotion used = motion;
    const int available = (motion.frames() - o.first + step - 1) / step;
    const int n = o.frames > 0 ? std::min(o.frames, available) : available;
    if (o.frames > available)
      throw Error(fmt::format("{}: {} frames asked for, it has {} from frame {} at every {}th", o.bvh.string(),
                              o.frames, available, o.first, step));
    used.values.resize(n, motion.channel_count);
    for (int f = 0; f < n; ++f) used.values.row(f) = motion.values.row(o.first + f * step);
    const Retargeting r = retarget(used, model);
    fitted = r.body;
    poses = r.poses;
    joints = r.joints;
    sum.residual_mm = r.residual_mm;
    sum.mean_residual_mm = r.mean_residual_mm;
    sum.source = o.bvh.filename().string();
  }
  sum.retarget_s = since(t_start);
  sum.frames = int(poses.size());
  sum.fps = fps;
  const BodyModel subject = fitted.varied(o.seed, o.variation, false);

  std::vector<Camera> cams = o.rig ? load_rig(*o.rig) : room_rig();
  sum.cameras = int(cams.size());
  sum.width = cams[0].width;
  sum.height = cams[0].height;
  SubjectRenderer renderer(cams, o.render);

  // Everything goes into a folder beside the output, renamed into place at the end.
  const std::filesystem::path out = std::filesystem::absolute(o.out).lexically_normal();
  if (std::filesystem::exists(out) && !o.force && !std::filesystem::is_empty(out))
    throw Error(fmt::format("{}: the output folder exists and is not empty (--force replaces it)", out.string()));
  std::filesystem::create_directories(out.parent_path());
  const std::filesystem::path tmp =
      out.parent_path() / fmt::format(".{}.partial-{}", out.filename().string(), ::getpid());
  std::filesystem::remove_all(tmp);
  struct Cleanup {
    std::filesystem::path p;
    ~Cleanup() {
      std::error_code ec;
      if (!p.empty()) std::filesystem::remove_all(p, ec);
    }
  } cleanup{tmp};
  for (const auto& c : cams) {
    std::filesystem::create_directories(tmp / "masks" / c.name);
    if (o.images) std::filesystem::create_directories(tmp / "images" / c.name);
    if (o.background_frames > 0) std::filesystem::create_directories(tmp / "background" / c.name);
  }
  std::filesystem::create_directories(tmp / "calib");
  std::filesystem::create_directories(tmp / "gt");

  // The volume: the joints' extent over the sequence, 0.4 m around it, the floor to 2.1 m at least.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& f : joints)
    for (const auto& p : f) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  const double floor_z = std::min(0.0, lo.z());
  lo -= Eigen::Vector3d::Constant(0.4);
  hi += Eigen::Vector3d::Constant(0.4);
  lo.z() = floor_z;
  hi.z() = std::max(2.1, hi.z());
  auto rounded = [&](double v, bool up) { return (up ? std::ceil(v / 0.1) : std::floor(v / 0.1)) * 0.1; };

  // dataset.toml through Dataset::save, the writer beside the reader.
  auto one_decimal = [](double v) { return std::round(v * 10) / 10; };
  Dataset ds;
  ds.name = out.filename().string();
  ds.fps = fps;
  ds.frames = sum.frames;
  ds.body = tmp / "body.toml";
  ds.initial_pose = tmp / "initial_pose.csv";
  ds.volume_min = {one_decimal(rounded(lo.x(), false)), one_decimal(rounded(lo.y(), false)),
                   one_decimal(rounded(lo.z(), false))};
  ds.volume_max = {one_decimal(rounded(hi.x(), true)), one_decimal(rounded(hi.y(), true)),
                   one_decimal(rounded(hi.z(), true))};
  ds.voxel_size = o.voxel_size;
  ds.joints = tmp / "gt" / "joints.csv";
  ds.angles = tmp / "gt" / "angles.csv";
  for (std::size_t c = 0; c < cams.size(); ++c) {
    DatasetCamera dc;
    dc.camera = o.noise.miscalibrate(cams[c], o.seed, int(c));
    dc.calibration = tmp / "calib" / (cams[c].name + ".yml");
    write_opencv_camera(dc.camera, dc.calibration);
    dc.masks = fmt::format("masks/{}/%04d.png", cams[c].name);
    if (o.images) dc.images = fmt::format("images/{}/%04d.png", cams[c].name);
    for (int k = 0; k < o.background_frames; ++k) {
      dc.background.push_back(tmp / fmt::format("background/{}/{:03d}.png", cams[c].name, k));
      write_png(dc.background.back(), renderer.empty_frame(int(c), o.seed, -1 - k));
    }
    ds.cameras.push_back(std::move(dc));
  }

  std::vector<int> dropped(cams.size(), 0);
  Progress bar("render", sum.frames, "frames");  // unless the caller reports progress itself
  for (int f = 0; f < sum.frames; ++f) {
    auto t0 = std::chrono::steady_clock::now();
    const RenderedFrame fr = renderer.render(subject, poses[std::size_t(f)], o.seed, f);
    sum.render_s += since(t0);
    t0 = std::chrono::steady_clock::now();
    tbb::parallel_for(0, int(cams.size()), [&](int c) {
      const cv::Mat mask = o.noise.apply(fr.masks[std::size_t(c)], o.seed, c, f);
      if (mask.empty()) {  // a dropped frame: neither mask nor image
        ++dropped[std::size_t(c)];
        return;
      }
      const std::string name = fmt::format("{:04d}.png", f);
      write_png(tmp / "masks" / cams[std::size_t(c)].name / name, mask);
      if (o.images) write_png(tmp / "images" / cams[std::size_t(c)].name / name, fr.images[std::size_t(c)]);
    });
    sum.write_s += since(t0);
    if (progress) progress(f + 1, sum.frames);
    else bar.update(f + 1);
  }
  bar.finish();
  for (const int d : dropped) sum.dropped += d;

  const auto t0 = std::chrono::steady_clock::now();
  ds.save(tmp,
          fmt::format("Written by mocap-synth from {} (seed {}); format: docs/dataset-format.md", sum.source, o.seed));
  fitted.save(tmp / "body.toml");
  subject.save(tmp / "subject.toml");
  write_poses_csv(tmp / "initial_pose.csv", fitted, {poses.front()});
  write_poses_csv(tmp / "gt" / "angles.csv", fitted, poses);
  write_joints_csv(tmp / "gt" / "joints.csv", joints);
  nlohmann::ordered_json info{
      {"source", sum.source},          {"seed", o.seed},
      {"frames", sum.frames},          {"fps", fps},
      {"cameras", cams.size()},        {"variation", o.variation},
      {"dropped_frames", sum.dropped}, {"mean_fit_residual_mm", std::round(sum.mean_residual_mm * 1000) / 1000}};
  nlohmann::ordered_json residuals = nlohmann::ordered_json::object();
  if (sum.residual_mm)
    for (std::size_t j = 0; j < kJointCount; ++j)
      residuals[std::string(kJointNames[j])] = std::round((*sum.residual_mm)[j] * 1000) / 1000;
  info["fit_residual_mm"] = residuals;
  write_text_atomically(tmp / "synth.json", info.dump(2) + "\n");
  // Into place: an old folder (with --force) goes only once the new one is complete.
  if (std::filesystem::exists(out)) {
    const auto old = out.parent_path() / fmt::format(".{}.old-{}", out.filename().string(), ::getpid());
    std::filesystem::rename(out, old);
    std::filesystem::rename(tmp, out);
    std::filesystem::remove_all(old);
  } else {
    std::filesystem::rename(tmp, out);
  }
  cleanup.p.clear();
  sum.write_s += since(t0);
  return sum;
}

}  // namespace mocap::pipeline
