// The bad-input matrix (docs/errors.md): for every kind of input a user gives mocap's tools,
// broken in the ways inputs break, the exact outcome: the exit code, a message that names the
// file and the problem, and no output folder left behind (or, where the run can go on without
// the input, a warning and a complete output). The table it checks is written to
// build/tests/errors.md, from which docs/errors.md is made.
#include "mocap/pipeline/synth.h"
#include "mocap/camera.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <functional>
#include <sstream>
#include <thread>
#include <unistd.h>
#include <atomic>

using namespace mocap;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void put(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary | std::ios::trunc) << text;
}
void replace_in(const fs::path& p, const std::string& from, const std::string& to) {
  std::string s = slurp(p);
  const auto at = s.find(from);
  REQUIRE_MESSAGE(at != std::string::npos, from << " not in " << p.string());
  s.replace(at, from.size(), to);
  put(p, s);
}

// A valid 3-frame dataset (masks only), made once, copied for each case.
const fs::path& base_dataset() {
  static const fs::path dir = [] {
    const auto d = test::scratch_dir("errors-base");
    pipeline::SynthOptions o;
    o.demo = true;
    o.frames = 3;
    o.images = true;
    o.background_frames = 5;
    o.out = d / "ds";
    pipeline::make_dataset(o);
    return d / "ds";
  }();
  return dir;
}

const char* kGoodBvh =
    "HIERARCHY\nROOT hip\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n}\nMOTION\n"
    "Frames: 2\nFrame Time: 0.01\n0 0 0\n1 1 1\n";

struct Case {
  std::string kind, what;
  // Prepares files in `dir` (a copy of the base dataset is at dir/ds) and returns the command line.
  std::function<std::string(const fs::path& dir)> setup;
  int exit = 1;
  std::vector<std::string> message;  // every part must appear in the output
  bool output_expected = false;      // a run that goes on: dir/out must hold metrics.json
};

std::string tool(const char* name) { return (test::bin_dir() / name).string(); }
std::string run_ds(const fs::path& d, const std::string& extra = "") {
  return fmt::format("{} --dataset {} --filter apf --out {} {}", tool("mocap-run"), (d / "ds").string(),
                     (d / "out").string(), extra);
}
// The same without the subject calibration, for cases about what the run itself does with a
// fault (the calibration tracks the same frames first: two cases keep it, so that it meets a
// broken mask and a broken image too, and the others need not pay for it again).
std::string run_ds_uncalibrated(const fs::path& d) { return run_ds(d, "--set body.calibrate=false"); }
std::string run_cfg(const fs::path& d, const std::string& config_text) {
  put(d / "run.toml", config_text);
  return fmt::format("{} --config {} --dataset {} --out {}", tool("mocap-run"), (d / "run.toml").string(),
                     (d / "ds").string(), (d / "out").string());
}
std::string synth_bvh(const fs::path& d, const std::string& bvh_text, const std::string& extra = "") {
  put(d / "m.bvh", bvh_text);
  return fmt::format("{} --bvh {} --out {} {}", tool("mocap-synth"), (d / "m.bvh").string(), (d / "out").string(),
                     extra);
}
std::string garbage() {
  std::string g;
  for (int i = 0; i < 512; ++i) g += char((i * 97 + 13) & 0xff);
  return g;
}
std::string bad_plugin(const char* file) { return (test::bad_plugin_dir() / file).string(); }

std::vector<Case> cases() {
  std::vector<Case> c;
  const std::string frames = "MOTION\nFrames: 2\nFrame Time: 0.01\n";
  const std::string head = "HIERARCHY\nROOT hip\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n}\n";
  // ---- BVH (mocap-synth --bvh) --------------------------------------------------------------
  c.push_back({"BVH", "empty file", [](auto d) { return synth_bvh(d, ""); }, 1, {"m.bvh", "HIERARCHY"}});
  c.push_back({"BVH", "binary garbage", [](auto d) { return synth_bvh(d, garbage()); }, 1, {"m.bvh:1"}});
  c.push_back({"BVH",
               "cut mid-motion",
               [=](auto d) { return synth_bvh(d, head + frames + "0 0 0\n1 1"); },
               1,
               {"m.bvh", "truncated"}});
  c.push_back({"BVH",
               "wrong channel count",
               [=](auto d) {
                 return synth_bvh(
                     d,
                     "HIERARCHY\nROOT hip\n{\n OFFSET 0 0 0\n CHANNELS 4 Xposition Yposition Zposition\n}\n" + frames);
               },
               1,
               {"m.bvh:5"}});
  c.push_back({"BVH",
               "unknown channel name",
               [=](auto d) {
                 return synth_bvh(
                     d,
                     "HIERARCHY\nROOT hip\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Wposition\n}\n" + frames);
               },
               1,
               {"m.bvh:5", "unknown channel name 'Wposition'"}});
  c.push_back({"BVH",
               "negative frame count",
               [=](auto d) { return synth_bvh(d, head + "MOTION\nFrames: -4\nFrame Time: 0.01\n"); },
               1,
               {"m.bvh:8", "negative frame count"}});
  c.push_back({"BVH",
               "NaN in the motion",
               [=](auto d) { return synth_bvh(d, head + frames + "0 0 0\nnan 1 1\n"); },
               1,
               {"m.bvh:11"}});
  c.push_back({"BVH",
               "a huge number (1e999)",
               [=](auto d) { return synth_bvh(d, head + frames + "0 0 0\n1e999 1 1\n"); },
               1,
               {"m.bvh:11"}});
  c.push_back({"BVH",
               "zero frame time",
               [=](auto d) { return synth_bvh(d, head + "MOTION\nFrames: 2\nFrame Time: 0\n0 0 0\n1 1 1\n"); },
               1,
               {"m.bvh:9", "frame time"}});
  c.push_back({"BVH", "no MOTION section", [=](auto d) { return synth_bvh(d, head); }, 1, {"m.bvh", "MOTION"}});
  c.push_back({"BVH",
               "a skeleton without the 15 joints",
               [](auto d) { return synth_bvh(d, kGoodBvh); },
               1,
               {"m.bvh", "cannot find the 15 HumanEva joints"}});
  c.push_back({"BVH",
               "missing file",
               [](auto d) {
                 return fmt::format("{} --bvh {} --out {}", tool("mocap-synth"), (d / "nope.bvh").string(),
                                    (d / "out").string());
               },
               2,
               {"nope.bvh"}});
  c.push_back({"BVH",
               "more frames asked for than it has",
               [](auto d) {
                 return fmt::format("{} --bvh {} --frames 400 --bvh-fps 120 --out {}", tool("mocap-synth"),
                                    (test::data_dir() / "mocap/cmu/02_01.bvh").string(), (d / "out").string());
               },
               1,
               {"02_01.bvh", "400 frames asked for"}});
  // ---- calibrations (a dataset's camera) -----------------------------------------------------
  auto with_cal = [](const std::string& name, const std::string& text) {
    return [=](const fs::path& d) {
      put(d / "ds" / "calib" / name, text);
      replace_in(d / "ds" / "dataset.toml", "calib/C2.yml", "calib/" + name);
      return run_ds(d);
    };
  };
  const std::string cal_ok = "584\n584\n320\n240\n0\n-0.32\n0.14\n0\n0\n0\n1\n0\n0\n0\n0\n-1\n0\n1\n0\n0\n0\n3000\n";
  c.push_back({"calibration (.cal)",
               "truncated (10 numbers)",
               with_cal("c.cal", "584\n584\n320\n240\n0\n0\n0\n0\n0\n0\n"),
               1,
               {"c.cal", "this one holds 10"}});
  c.push_back({"calibration (.cal)", "binary garbage", with_cal("c.cal", garbage()), 1, {"c.cal"}});
  c.push_back({"calibration (.cal)", "NaN focal length", with_cal("c.cal", "nan" + cal_ok.substr(3)), 1, {"c.cal"}});
  c.push_back({"calibration (.cal)",
               "R is not a rotation",
               with_cal("c.cal", "584\n584\n320\n240\n0\n0\n0\n0\n0\n0\n2\n0\n0\n0\n2\n0\n0\n0\n2\n0\n0\n3000\n"),
               1,
               {"c.cal", "rotation"}});
  c.push_back(
      {"calibration (.cal)", "zero focal length", with_cal("c.cal", "0\n0" + cal_ok.substr(7)), 1, {"c.cal", "focal"}});
  c.push_back({"calibration (YAML)", "empty file", with_cal("c.yml", ""), 1, {"c.yml"}});
  c.push_back({"calibration (YAML)", "garbage", with_cal("c.yml", "%YAML:1.0\n---\n: : [ {\n"), 1, {"c.yml"}});
  c.push_back({"calibration (YAML)",
               "no camera_matrix",
               with_cal("c.yml", "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"),
               1,
               {"c.yml", "camera_matrix"}});
  c.push_back({"calibration (JSON)", "garbage", with_cal("c.json", "{ \"camera_matrix\": [1, 2"), 1, {"c.json"}});
  c.push_back({"calibration", "unknown file type", with_cal("c.txt", "1 2 3\n"), 1, {"c.txt"}});
  c.push_back({"calibration",
               "missing file",
               [](auto d) {
                 fs::remove(d / "ds" / "calib" / "C3.yml");
                 return run_ds(d);
               },
               1,
               {"C3.yml"}});
  c.push_back({"calibration",
               "image size differs from the dataset's",
               [](auto d) {
                 replace_in(d / "ds" / "dataset.toml", "name = \"C2\"", "name = \"C2\"\nwidth = 320");
                 return run_ds(d);
               },
               1,
               {"dataset.toml", "camera[1].width", "differs from the calibration"}});
  // ---- dataset.toml --------------------------------------------------------------------------
  auto with_toml = [](const std::string& text) {
    return [=](const fs::path& d) {
      put(d / "ds" / "dataset.toml", text);
      return run_ds(d);
    };
  };
  auto edit_toml = [](const std::string& from, const std::string& to) {
    return [=](const fs::path& d) {
      replace_in(d / "ds" / "dataset.toml", from, to);
      return run_ds(d);
    };
  };
  c.push_back({"dataset.toml", "empty file", with_toml(""), 1, {"dataset.toml", "frames"}});
  c.push_back({"dataset.toml", "binary garbage", with_toml(garbage()), 1, {"dataset.toml:"}});
  c.push_back({"dataset.toml",
               "frames is text",
               edit_toml("frames = 3", "frames = \"three\""),
               1,
               {"dataset.toml:", "key 'frames'"}});
  c.push_back({"dataset.toml",
               "negative frames",
               edit_toml("frames = 3", "frames = -3"),
               1,
               {"dataset.toml:", "key 'frames'"}});
  c.push_back({"dataset.toml",
               "unknown key",
               edit_toml("frames = 3", "frames = 3\nframs = 4"),
               1,
               {"dataset.toml:5", "unknown key 'frams'"}});
  c.push_back({"dataset.toml",
               "volume min above max",
               [](auto d) {
                 std::string t = slurp(d / "ds" / "dataset.toml");
                 const auto at = t.find("min = [");
                 t.replace(at, t.find('\n', at) - at, "min = [5.0, 5.0, 5.0]");
                 put(d / "ds" / "dataset.toml", t);
                 return run_ds(d);
               },
               1,
               {"dataset.toml:", "volume.max", "positive size"}});
  c.push_back({"dataset.toml",
               "NaN voxel size",
               edit_toml("voxel_size = 0.02", "voxel_size = nan"),
               1,
               {"dataset.toml:", "key 'volume.voxel_size'"}});
  c.push_back({"dataset.toml",
               "huge voxel size",
               edit_toml("voxel_size = 0.02", "voxel_size = 1e300"),
               1,
               {"dataset.toml:", "key 'volume.voxel_size'"}});
  c.push_back({"dataset.toml",
               "a pattern without %d",
               edit_toml("masks/C1/%04d.png", "masks/C1/frame.png"),
               1,
               {"dataset.toml:", "camera[0].masks"}});
  c.push_back({"dataset.toml",
               "ground-truth file missing",
               [](auto d) {
                 fs::remove(d / "ds" / "gt" / "joints.csv");
                 return run_ds(d);
               },
               1,
               {"dataset.toml:", "ground_truth.joints", "joints.csv"}});
  c.push_back({"dataset.toml",
               "background frame missing",
               [](auto d) {
                 fs::remove(d / "ds" / "background" / "C4" / "000.png");
                 return run_ds(d);
               },
               1,
               {"dataset.toml:", "background", "000.png"}});
  c.push_back({"dataset",
               "folder missing",
               [](auto d) {
                 return fmt::format("{} --dataset {} --filter apf --out {}", tool("mocap-run"),
                                    (d / "nowhere").string(), (d / "out").string());
               },
               1,
               {"nowhere", "not found"}});
  // ---- images and masks during a run (the run goes on without them and says so) -------------
  c.push_back({"mask",
               "wrong size",
               [](auto d) {
                 cv::imwrite((d / "ds" / "masks" / "C2" / "0001.png").string(),
                             cv::Mat(240, 320, CV_8U, cv::Scalar(255)));
                 return run_ds(d);
               },
               0,
               {"0001.png", "320", "C2 sits this frame out"},
               true});
  c.push_back({"mask",
               "corrupt PNG",
               [](auto d) {
                 put(d / "ds" / "masks" / "C3" / "0002.png", "\x89PNG\r\n\x1a\n" + garbage());
                 return run_ds_uncalibrated(d);
               },
               0,
               {"0002.png", "C3 sits this frame out"},
               true});
  c.push_back({"mask",
               "missing from frame 1 on",
               [](auto d) {
                 fs::remove(d / "ds" / "masks" / "C1" / "0001.png");
                 fs::remove(d / "ds" / "masks" / "C1" / "0002.png");
                 return run_ds_uncalibrated(d);
               },
               0,
               {"frame 1:", "frame 2:", "C1 sits this frame out"},
               true});
  c.push_back({"mask",
               "a folder in its place",
               [](auto d) {
                 fs::remove(d / "ds" / "masks" / "C4" / "0000.png");
                 fs::create_directories(d / "ds" / "masks" / "C4" / "0000.png");
                 return run_ds_uncalibrated(d);
               },
               0,
               {"0000.png", "C4 sits this frame out"},
               true});
  c.push_back({"image",
               "corrupt image (segmentation path)",
               [](auto d) {
                 std::string t = slurp(d / "ds" / "dataset.toml");
                 for (std::string::size_type at; (at = t.find("masks = ")) != std::string::npos;)
                   t.erase(at, t.find('\n', at) - at + 1);
                 put(d / "ds" / "dataset.toml", t);
                 put(d / "ds" / "images" / "C2" / "0001.png", garbage());
                 return run_ds(d);
               },
               0,
               {"0001.png", "C2 sits this frame out"},
               true});
  auto images_only = [](const fs::path& d) {
    std::string t = slurp(d / "ds" / "dataset.toml");
    for (std::string::size_type at; (at = t.find("masks = ")) != std::string::npos;)
      t.erase(at, t.find('\n', at) - at + 1);
    put(d / "ds" / "dataset.toml", t);
  };
  c.push_back({"image",
               "wrong size (segmentation path)",
               [=](auto d) {
                 images_only(d);
                 cv::imwrite((d / "ds" / "images" / "C3" / "0001.png").string(),
                             cv::Mat(240, 320, CV_8U, cv::Scalar(9)));
                 return run_ds_uncalibrated(d);
               },
               0,
               {"0001.png", "C3 sits this frame out"},
               true});
  c.push_back({"image",
               "a background frame corrupt",
               [=](auto d) {
                 images_only(d);
                 put(d / "ds" / "background" / "C2" / "000.png", "\x89PNG\r\n\x1a\n");
                 return run_ds(d);
               },
               1,
               {"000.png"}});
  // ---- run config -----------------------------------------------------------------------------
  c.push_back(
      {"run config", "empty: no filter", [](auto d) { return run_cfg(d, ""); }, 1, {"run.toml", "key 'filter.type'"}});
  c.push_back({"run config", "binary garbage", [](auto d) { return run_cfg(d, garbage()); }, 1, {"run.toml:"}});
  c.push_back({"run config",
               "unknown key",
               [](auto d) { return run_cfg(d, "[filter]\ntype = \"apf\"\n[run]\nframez = 3\n"); },
               1,
               {"run.toml", "run.framez"}});
  c.push_back({"run config",
               "wrong type",
               [](auto d) { return run_cfg(d, "[filter]\ntype = \"apf\"\n[run]\nframes = \"all\"\n"); },
               1,
               {"run.toml:4", "key 'run.frames'"}});
  c.push_back({"run config",
               "out of range",
               [](auto d) { return run_cfg(d, "[filter]\ntype = \"apf\"\n[run]\nthreads = -2\n"); },
               1,
               {"run.toml:4", "key 'run.threads'", "out of range"}});
  c.push_back({"run config",
               "NaN",
               [](auto d) { return run_cfg(d, "[filter]\ntype = \"apf\"\n[likelihood]\nlambda = nan\n"); },
               1,
               {"run.toml:4", "key 'likelihood.lambda'"}});
  c.push_back({"run config",
               "huge number",
               [](auto d) { return run_cfg(d, "[filter]\ntype = \"apf\"\n[run]\nframes = 99999999999999\n"); },
               1,
               {"run.toml:4", "key 'run.frames'"}});
  c.push_back({"run config",
               "unknown likelihood mode",
               [](auto d) { return run_cfg(d, "[filter]\ntype = \"apf\"\n[likelihood]\nmode = \"best\"\n"); },
               1,
               {"run.toml:4", "likelihood.mode"}});
  c.push_back({"run config",
               "a filter option out of range",
               [](auto d) { return run_cfg(d, "[filter]\ntype = \"apf\"\nparticles = 0\n"); },
               1,
               {"run.toml:3", "filter.particles"}});
  c.push_back({"run config",
               "a filter option nobody reads",
               [](auto d) { return run_cfg(d, "[filter]\ntype = \"apf\"\nparticels = 100\n"); },
               1,
               {"run.toml:3", "filter.particels"}});
  c.push_back({"run config",
               "body file missing",
               [](auto d) { return run_cfg(d, "[filter]\ntype = \"apf\"\n[body]\nfile = \"nobody.toml\"\n"); },
               1,
               {"run.toml:4", "nobody.toml"}});
  c.push_back({"run config",
               "missing file",
               [](auto d) { return fmt::format("{} --config {}", tool("mocap-run"), (d / "none.toml").string()); },
               1,
               {"none.toml"}});
  // ---- body file --------------------------------------------------------------------------------
  auto with_body = [](const std::string& from, const std::string& to) {
    return [=](const fs::path& d) {
      put(d / "body.toml", slurp(test::config_dir() / "body" / "default.toml"));
      replace_in(d / "body.toml", from, to);
      return run_cfg(d, fmt::format("[filter]\ntype = \"apf\"\n[body]\nfile = \"{}\"\n", (d / "body.toml").string()));
    };
  };
  c.push_back({"body file",
               "unknown axis",
               with_body("axis = \"tz\"", "axis = \"up\""),
               1,
               {"body.toml:", "'up' is not one of"}});
  c.push_back({"body file",
               "min above max",
               with_body("min = 0.0, max = 150.0", "min = 160.0, max = 150.0"),
               1,
               {"body.toml:", "max must not be below min"}});
  c.push_back({"body file",
               "exponent out of range",
               with_body("exponents = [1.0, 1.0]", "exponents = [3.0, 1.0]"),
               1,
               {"body.toml:", "exponents must lie in (0, 2]"}});
  c.push_back({"body file",
               "a parent not defined",
               with_body("parent = \"torso\"", "parent = \"chest\""),
               1,
               {"body.toml:", "'chest' is not a link defined above"}});
  c.push_back({"body file", "a joint not placed", with_body("rankle = {", "r_ankle = {"), 1, {"body.toml:", "rankle"}});
  c.push_back({"body file",
               "NaN semi-axis",
               with_body("semi_axes = [0.165", "semi_axes = [nan"),
               1,
               {"body.toml:", "semi_axes", "not a finite number"}});
  c.push_back({"body file",
               "a DoF named twice",
               with_body("name = \"root_ty\"", "name = \"root_tx\""),
               1,
               {"body.toml:", "'root_tx' is defined twice"}});
  // ---- CSV files --------------------------------------------------------------------------------
  c.push_back({"joints CSV",
               "wrong header",
               [](auto d) {
                 replace_in(d / "ds" / "gt" / "joints.csv", "pelvis_x", "pelvis_q");
                 return run_ds(d);
               },
               1,
               {"joints.csv:1"}});
  c.push_back({"joints CSV",
               "a short row",
               [](auto d) {
                 std::string t = slurp(d / "ds" / "gt" / "joints.csv");
                 t = t.substr(0, t.rfind(',')) + "\n";
                 put(d / "ds" / "gt" / "joints.csv", t);
                 return run_ds(d);
               },
               1,
               {"joints.csv:4"}});
  c.push_back({"joints CSV",
               "NaN",
               [](auto d) {
                 std::string t = slurp(d / "ds" / "gt" / "joints.csv");
                 const auto at = t.find('\n') + 3;
                 t.replace(at, t.find(',', at) - at, "nan");
                 put(d / "ds" / "gt" / "joints.csv", t);
                 return run_ds(d);
               },
               1,
               {"joints.csv:2", "not finite"}});
  c.push_back({"joints CSV",
               "fewer frames than the dataset",
               [](auto d) {
                 std::string t = slurp(d / "ds" / "gt" / "joints.csv");
                 t = t.substr(0, t.rfind('\n', t.size() - 2) + 1);
                 put(d / "ds" / "gt" / "joints.csv", t);
                 return run_ds(d);
               },
               1,
               {"joints.csv", "frames"}});
  c.push_back({"poses CSV",
               "a DoF column missing",
               [](auto d) {
                 replace_in(d / "ds" / "initial_pose.csv", "root_yaw", "root_yew");
                 return run_ds(d);
               },
               1,
               {"initial_pose.csv:1"}});
  c.push_back({"poses CSV",
               "binary garbage",
               [](auto d) {
                 put(d / "ds" / "gt" / "angles.csv", garbage());
                 return run_ds(d);
               },
               1,
               {"angles.csv"}});
  c.push_back({"poses CSV",
               "Inf angle",
               [](auto d) {
                 std::string t = slurp(d / "ds" / "initial_pose.csv");
                 t.replace(t.rfind(','), std::string::npos, ",inf\n");
                 put(d / "ds" / "initial_pose.csv", t);
                 return run_ds(d);
               },
               1,
               {"initial_pose.csv:2", "not finite"}});
  // ---- plugins ----------------------------------------------------------------------------------
  auto plugin = [](const std::string& path, const std::string& seed = "") {
    return [=](const fs::path& d) {
      return run_cfg(
          d, fmt::format("[filter]\ntype = \"{}\"\n{}", path, seed.empty() ? "" : "[run]\nseed = " + seed + "\n"));
    };
  };
  c.push_back({"plugin", "not found", plugin("nosuchfilter"), 1, {"filter plugin 'nosuchfilter' not found"}});
  c.push_back({"plugin", "wrong ABI version", plugin(bad_plugin("bad_abi.so")), 1, {"bad_abi.so", "ABI"}});
  c.push_back({"plugin", "wrong kind", plugin(bad_plugin("wrong_kind.so")), 1, {"wrong_kind.so", "kind"}});
  c.push_back(
      {"plugin", "built by another build", plugin(bad_plugin("wrong_build.so")), 1, {"wrong_build.so", "build"}});
  c.push_back({"plugin", "no entry point", plugin(bad_plugin("no_entry.so")), 1, {"no_entry.so"}});
  c.push_back({"plugin", "not a shared library", plugin(bad_plugin("not_a_library.so")), 1, {"not_a_library.so"}});
  c.push_back(
      {"plugin", "throws when created", plugin(bad_plugin("throws_on_create.so"), "666"), 1, {"refusing seed 666"}});
  c.push_back({"plugin", "throws in a step", plugin(bad_plugin("throws_on_create.so")), 1, {"step failed on purpose"}});
  // ---- mocap-synth's own inputs -----------------------------------------------------------------
  c.push_back({"noise file",
               "unknown key",
               [](auto d) {
                 put(d / "noise.toml", "[noise]\nholes = 3\n");
                 return fmt::format("{} --demo --out {} --noise {}", tool("mocap-synth"), (d / "out").string(),
                                    (d / "noise.toml").string());
               },
               1,
               {"noise.toml", "noise.holes"}});
  c.push_back({"rig file",
               "no focal length",
               [](auto d) {
                 put(d / "rig.toml",
                     "[[camera]]\nname = \"A\"\nposition = [1, 1, 2]\ntarget = [0, 0, 1]\nsize = [64, 48]\n");
                 return fmt::format("{} --demo --out {} --rig {}", tool("mocap-synth"), (d / "out").string(),
                                    (d / "rig.toml").string());
               },
               1,
               {"rig.toml:1", "camera[0].focal"}});
  c.push_back({"synth config",
               "wrong type",
               [](auto d) {
                 put(d / "synth.toml", "[synth]\ndemo = true\nframes = \"ten\"\n");
                 return fmt::format("{} --config {} --out {}", tool("mocap-synth"), (d / "synth.toml").string(),
                                    (d / "out").string());
               },
               1,
               {"synth.toml:3", "synth.frames"}});
  // ---- mocap-eval suites ------------------------------------------------------------------------
  c.push_back(
      {"eval suite",
       "a dataset folder that is not one",
       [](auto d) {
         put(d / "apf.toml", "[filter]\ntype = \"apf\"\n");
         put(d / "suite.toml", "[[dataset]]\npath = \"nowhere\"\n[[tracker]]\nname = \"A\"\nconfig = \"apf.toml\"\n");
         return fmt::format("{} {} --out {}", tool("mocap-eval"), (d / "suite.toml").string(), (d / "out").string());
       },
       1,
       {"suite.toml:2", "not a dataset folder"}});
  c.push_back({"eval suite",
               "no trackers",
               [](auto d) {
                 put(d / "suite.toml", fmt::format("[[dataset]]\npath = \"{}\"\n", (d / "ds").string()));
                 return fmt::format("{} {} --out {}", tool("mocap-eval"), (d / "suite.toml").string(),
                                    (d / "out").string());
               },
               1,
               {"suite.toml", "at least one [[tracker]]"}});
  c.push_back({"eval suite",
               "a tracker config missing",
               [](auto d) {
                 put(d / "suite.toml",
                     fmt::format("[[dataset]]\npath = \"{}\"\n[[tracker]]\nname = \"A\"\nconfig = \"x.toml\"\n",
                                 (d / "ds").string()));
                 return fmt::format("{} {} --out {}", tool("mocap-eval"), (d / "suite.toml").string(),
                                    (d / "out").string());
               },
               1,
               {"suite.toml:5", "x.toml"}});
  // ---- faults: a full disk, permissions ---------------------------------------------------------
  auto disk_full = [](long bytes, const std::string& cmd) {
    return fmt::format(
        "env MOCAP_TEST_DISK_BYTES={} LD_PRELOAD={} ASAN_OPTIONS=${{ASAN_OPTIONS:-}}:verify_asan_link_order=0 {}",
        bytes, MOCAP_TEST_DISK_FULL, cmd);
  };
  c.push_back({"disk",
               "full while mocap-run writes its outputs",
               [=](auto d) { return disk_full(20000, run_ds_uncalibrated(d)); },
               1,
               {"write failed: No space left on device"}});
  c.push_back({"disk",
               "full at the end of a run (the last outputs)",
               [=](auto d) {
                 return disk_full(
                     20000,
                     run_cfg(d, "[filter]\ntype = \"apf\"\n[body]\ncalibrate = false\n[output]\noverlay_every = 0\n"));
               },
               1,
               {"write failed: No space left on device"}});
  c.push_back({"disk",
               "full while mocap-synth writes a dataset",
               [=](auto d) {
                 return disk_full(
                     300000, fmt::format("{} --demo --frames 3 --out {}", tool("mocap-synth"), (d / "out").string()));
               },
               1,
               {"write failed: No space left on device"}});
  // As root, permissions bind only once the program runs as another user (nobody).
  auto as_user = [](const fs::path& d, const std::string& cmd) {
    fs::permissions(d, fs::perms::all);
    return ::geteuid() == 0 ? "setpriv --reuid=65534 --regid=65534 --clear-groups " + cmd : cmd;
  };
  c.push_back({"permissions",
               "an unreadable calibration",
               [=](auto d) {
                 fs::permissions(d / "ds" / "calib" / "C2.yml", fs::perms::none);
                 return as_user(d, run_ds(d));
               },
               1,
               {"C2.yml", "cannot open"}});
  c.push_back({"permissions",
               "an unreadable mask (the run goes on)",
               [=](auto d) {
                 fs::permissions(d / "ds" / "masks" / "C1" / "0001.png", fs::perms::none);
                 return as_user(d, run_ds_uncalibrated(d));
               },
               0,
               {"0001.png", "C1 sits this frame out"},
               true});
  c.push_back({"permissions",
               "an unreadable run config",
               [=](auto d) {
                 const std::string cmd = run_cfg(d, "[filter]\ntype = \"apf\"\n");
                 fs::permissions(d / "run.toml", fs::perms::none);
                 return as_user(d, cmd);
               },
               1,
               {"run.toml", "cannot open"}});
  c.push_back({"permissions",
               "an output folder that cannot be made",
               [=](auto d) {
                 fs::create_directories(d / "locked");
                 const std::string cmd = fmt::format("{} --dataset {} --filter apf --out {}", tool("mocap-run"),
                                                     (d / "ds").string(), (d / "locked" / "out").string());
                 fs::permissions(d / "locked", fs::perms::owner_read | fs::perms::owner_exec | fs::perms::others_read |
                                                   fs::perms::others_exec | fs::perms::group_read |
                                                   fs::perms::group_exec);
                 return as_user(d, cmd);
               },
               1,
               {"cannot create the output folder"}});
  c.push_back({"permissions",
               "an unreadable BVH",
               [=](auto d) {
                 const std::string cmd = synth_bvh(d, kGoodBvh);
                 fs::permissions(d / "m.bvh", fs::perms::none);
                 return as_user(d, cmd);
               },
               1,
               {"m.bvh"}});
  // ---- the command lines --------------------------------------------------------------------------
  c.push_back({"command line",
               "unknown option (mocap-run)",
               [](auto) { return tool("mocap-run") + " --frobnicate"; },
               2,
               {"frobnicate"}});
  c.push_back({"command line",
               "unknown option (mocap-synth)",
               [](auto) { return tool("mocap-synth") + " --frobnicate"; },
               2,
               {"frobnicate"}});
  c.push_back(
      {"command line", "--threads out of range", [](auto d) { return run_ds(d, "--threads -4"); }, 2, {"--threads"}});
  return c;
}

}  // namespace

TEST_CASE("the bad-input matrix: every case gives its exit code, its message and no half-written output") {
  const auto cs = cases();
  std::string table = "| # | input | case | exit | message |\n|---|---|---|---|---|\n";
  // Every case prepared here, its command run two at a time (each in its own folder), then checked.
  std::vector<fs::path> dirs;
  std::vector<std::string> cmds;
  for (std::size_t i = 0; i < cs.size(); ++i) {
    const auto d = test::scratch_dir(fmt::format("errors-{}", i + 1));
    fs::copy(base_dataset(), d / "ds", fs::copy_options::recursive);
    cmds.push_back(cs[i].setup(d));
    dirs.push_back(d);
  }
  std::vector<int> codes(cs.size(), -1);
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i; (i = next++) < cs.size();) {
      const int raw = std::system((cmds[i] + " > " + (dirs[i] / "log").string() + " 2>&1").c_str());
      codes[i] = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    }
  };
  std::thread a(worker), b(worker);
  a.join();
  b.join();
  int n = 0, passed = 0;
  for (const Case& k : cs) {
    ++n;
    const fs::path& d = dirs[std::size_t(n - 1)];
    const std::string& cmd = cmds[std::size_t(n - 1)];
    const int rc = codes[std::size_t(n - 1)];
    const std::string log = slurp(d / "log");
    INFO(n << ". " << k.kind << ": " << k.what << "\n$ " << cmd << "\n" << log);
    bool ok = rc == k.exit;
    CHECK(rc == k.exit);
    for (const auto& part : k.message) {
      CHECK_MESSAGE(log.find(part) != std::string::npos, "expected '" << part << "'");
      ok = ok && log.find(part) != std::string::npos;
    }
    CHECK(log.find("internal error") == std::string::npos);
    CHECK(log.find("Sanitizer") == std::string::npos);
    if (k.output_expected) {
      CHECK(fs::exists(d / "out" / "metrics.json"));
    } else {
      const bool empty = !fs::exists(d / "out") || fs::is_empty(d / "out");
      CHECK_MESSAGE(empty, "output left in " << (d / "out").string());
      ok = ok && empty;
    }
    passed += ok;
    // The message as the user sees it: the error line, or the warnings of a run that goes on
    // (the first line when there is neither, as for a command-line mistake).
    auto tidy = [&](std::string line) {
      for (const auto& [from, to] : {std::pair{d.string(), std::string("DIR")},
                                     std::pair{test::bin_dir().parent_path().string(), std::string("build")}})
        for (std::string::size_type at; (at = line.find(from)) != std::string::npos;) line.replace(at, from.size(), to);
      for (char& ch : line)
        if (ch == '|') ch = '/';
        else if (static_cast<unsigned char>(ch) < 0x20 || static_cast<unsigned char>(ch) >= 0x7f)
          ch = '?';  // garbage inputs, echoed
      return line;
    };
    std::string clean, first;
    std::istringstream in(log);
    for (std::string raw_line; std::getline(in, raw_line);) {
      const std::string line = tidy(raw_line);
      if (first.empty() && !line.empty()) first = line;
      const bool shown = (line.find("error") != std::string::npos || line.find("warning") != std::string::npos) &&
                         line.find("mean joint error") == std::string::npos;
      if (shown && clean.size() < 400) clean += (clean.empty() ? "" : " / ") + line;
    }
    if (clean.empty()) clean = first;
    table += fmt::format("| {} | {} | {} | {} | `{}` |\n", n, k.kind, k.what, rc, clean);
  }
  MESSAGE(passed << " of " << n << " cases as expected");
  CHECK(n >= 60);
  std::ofstream(test::bin_dir().parent_path() / "tests" / "errors.md") << table;
}
