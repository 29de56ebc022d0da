// mocap-run as a user runs it: on a dataset folder (rendered masks of a walking subject with
// ground truth), with each tracker, a missing frame of one camera, and bad input.
#include "common/run_metrics.h"
#include "common/scene.h"
#include "mocap/bvh.h"
#include "mocap/camera.h"
#include "mocap/dataset.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

using namespace mocap;

namespace {

const BodyModel& body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}

constexpr int kFrames = 10;

// A dataset in mocap's format: 4 cameras, rendered masks, ground truth.
const std::filesystem::path& dataset() {
  static const std::filesystem::path dir = [] {
    const auto d = test::scratch_dir("run-dataset");
    const auto cams = tools::room_rig();
    const BodyModel subject = body().varied(11, 0.08);
    std::vector<JointPositions> joints;
    std::vector<Eigen::VectorXd> truth;
    for (int f = 0; f < kFrames; ++f) {
      const Eigen::VectorXd q = tools::walking_motion(body(), f);
      truth.push_back(q);
      joints.push_back(subject.joint_positions(q));
      const auto masks = tools::render_masks(subject, q, cams);
      for (std::size_t c = 0; c < cams.size(); ++c) {
        std::filesystem::create_directories(d / "masks" / cams[c].name);
        cv::imwrite((d / "masks" / cams[c].name / fmt::format("{:04d}.png", f)).string(), masks[c]);
      }
    }
    std::filesystem::create_directories(d / "calib");
    std::filesystem::create_directories(d / "gt");
    std::ofstream toml(d / "dataset.toml");
    toml << "name = \"walk\"\nfps = 25\nframes = " << kFrames << "\n[volume]\nmin = [-1.5, -1.5, 0]\nmax = [1.5, 1.5, 2]\n"
         << "voxel_size = 0.02\n[ground_truth]\njoints = \"gt/joints.csv\"\nangles = \"gt/angles.csv\"\n";
    for (const auto& c : cams) {
      write_opencv_camera(c, d / "calib" / (c.name + ".yml"));
      toml << "[[camera]]\nname = \"" << c.name << "\"\ncalibration = \"calib/" << c.name << ".yml\"\nmasks = \"masks/"
           << c.name << "/%04d.png\"\n";
    }
    toml.close();
    write_joints_csv(d / "gt" / "joints.csv", joints);
    write_poses_csv(d / "gt" / "angles.csv", body(), truth);
    return d;
  }();
  return dir;
}

int run(const std::string& args) {
  const std::string cmd = (test::bin_dir() / "mocap-run").string() + " " + args + " > /dev/null 2> run.log";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double json_number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  REQUIRE(at != std::string::npos);
  return std::atof(json.c_str() + at + key.size() + 3);
}

}  // namespace

TEST_CASE("swapping trackers is one argument; each writes poses, joints and metrics") {
  for (const char* f : {"spf", "apf", "hsapf"}) {
    const auto out = test::scratch_dir(std::string("run-out-") + f);
    REQUIRE(run(fmt::format("--dataset {} --filter {} --out {} --threads 2", dataset().string(), f, out.string())) == 0);
    const std::string m = slurp(out / "metrics.json");
    const double mu = json_number(m, "mean_joint_error_mm");
    MESSAGE(std::string(f) << ": mean joint error " << mu << " mm, mean angle error " << json_number(m, "mean_angle_error_deg")
                           << " deg, " << json_number(m, "fps") << " frames/s");
    CHECK(mu < 150);
    CHECK(json_number(m, "frames") == kFrames);
    // Per-step timing: one step a frame here; the tracker's rate is its evaluations over its time.
    CHECK(json_number(m, "filter_steps") == kFrames);
    const double per_step = json_number(m, "seconds_per_step"), evals = json_number(m, "evaluations_per_step");
    CHECK(per_step > 0);
    CHECK(evals == doctest::Approx(json_number(m, "evaluations_per_frame")));
    CHECK(json_number(m, "tracker_evaluations_per_s") == doctest::Approx(evals / per_step).epsilon(0.02));
    CHECK(json_number(m, "likelihood_share_of_steps") > 0.0);
    CHECK(json_number(m, "likelihood_share_of_steps") <= 1.0);
    CHECK(read_poses_csv(out / "poses.csv", body(), kFrames).size() == kFrames);
    CHECK(read_joints_csv(out / "joints.csv", kFrames).size() == kFrames);
    BvhReadOptions keep;
    keep.skip_tpose = false;
    CHECK(read_bvh(out / "motion.bvh", keep).frames() == kFrames);
    CHECK(!cv::imread((out / "angles.png").string()).empty());
    CHECK(!cv::imread((out / "overlays" / "00000_C1.png").string()).empty());
  }
}

TEST_CASE("a missing frame of one camera: the run goes on and says so") {
  const auto d = test::scratch_dir("run-missing");
  std::filesystem::copy(dataset(), d, std::filesystem::copy_options::recursive);
  std::filesystem::remove(d / "masks" / "C2" / "0004.png");
  const auto out = d / "out";
  REQUIRE(run(fmt::format("--dataset {} --filter apf --out {}", d.string(), out.string())) == 0);
  CHECK(slurp("run.log").find("frame 4:") != std::string::npos);
  CHECK(slurp("run.log").find("C2 sits this frame out") != std::string::npos);
  CHECK(std::filesystem::exists(out / "metrics.json"));
}

TEST_CASE("bad input: a clear message, a non-zero exit, no output") {
  const auto d = test::scratch_dir("run-bad");
  std::filesystem::copy(dataset(), d, std::filesystem::copy_options::recursive);
  std::filesystem::remove(d / "calib" / "C3.yml");
  const auto out = d / "out";
  CHECK(run(fmt::format("--dataset {} --filter hsapf --out {}", d.string(), out.string())) == 1);
  CHECK(slurp("run.log").find("C3.yml") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(out / "metrics.json"));
  CHECK(run(fmt::format("--dataset {} --filter nosuchfilter", dataset().string())) == 1);
  CHECK(slurp("run.log").find("filter plugin 'nosuchfilter' not found") != std::string::npos);
  CHECK(run("--frobnicate") == 2);
}

namespace {
// metrics.json without its timings (the only values that may differ between two runs).
std::string without_timings(const std::string& json) {
  auto j = nlohmann::ordered_json::parse(json);
  for (const char* key : {"fps", "fps_whole_run", "seconds", "seconds_per_step", "tracker_evaluations_per_s",
                          "likelihood_share_of_steps"}) {
    CHECK(j.contains(key));
    j.erase(key);
  }
  return j.dump(1);
}
}  // namespace

TEST_CASE("the same seed gives byte-identical outputs on 1 and 2 threads") {
  const auto d = test::scratch_dir("run-threads");
  for (const char* f : {"hsapf", "apf"}) {
    REQUIRE(run(fmt::format("--dataset {} --filter {} --seed 7 --threads 1 --out {}", dataset().string(), f,
                            (d / f / "one").string())) == 0);
    REQUIRE(run(fmt::format("--dataset {} --filter {} --seed 7 --threads 2 --out {}", dataset().string(), f,
                            (d / f / "two").string())) == 0);
    for (const char* file : {"poses.csv", "joints.csv", "motion.bvh", "angles.png", "overlays/00000_C2.png"}) {
      const std::string a = slurp(d / f / "one" / file), b = slurp(d / f / "two" / file);
      CHECK(!a.empty());
      CHECK_MESSAGE(a == b, f << " " << file);
    }
    CHECK(without_timings(slurp(d / f / "one" / "metrics.json")) == without_timings(slurp(d / f / "two" / "metrics.json")));
    // Another seed, another run.
    REQUIRE(run(fmt::format("--dataset {} --filter {} --seed 8 --threads 2 --out {}", dataset().string(), f,
                            (d / f / "other").string())) == 0);
    CHECK(slurp(d / f / "one" / "poses.csv") != slurp(d / f / "other" / "poses.csv"));
  }
}

TEST_CASE("SIGINT stops a run cleanly: exit 130, every file valid for the frames done") {
  const auto d = test::scratch_dir("run-sigint");
  // A slow run: 400 filter steps on each frame.
  std::ofstream(d / "slow.toml") << "[run]\niterations = 400\n[filter]\ntype = \"hsapf\"\n";
  const auto out = d / "out";
  const std::string cmd = fmt::format("{} --config {} --dataset {} --out {} --threads 1 > {} 2>&1 & pid=$!; sleep 1.5; "
                                      "kill -INT $pid; wait $pid",
                                      (test::bin_dir() / "mocap-run").string(), (d / "slow.toml").string(),
                                      dataset().string(), out.string(), (d / "log").string());
  const int rc = std::system(("bash -c '" + cmd + "'").c_str());
  REQUIRE(WIFEXITED(rc));
  CHECK(WEXITSTATUS(rc) == 130);
  const std::string m = slurp(out / "metrics.json");
  CHECK(m.find("\"interrupted\": true") != std::string::npos);
  const int done = int(json_number(m, "frames"));
  CHECK(done < kFrames);
  CHECK(read_poses_csv(out / "poses.csv", body(), done).size() == std::size_t(done));
  CHECK(read_joints_csv(out / "joints.csv", done).size() == std::size_t(done));
  BvhReadOptions keep;
  keep.skip_tpose = false;
  if (done > 0) CHECK(read_bvh(out / "motion.bvh", keep).frames() == done);
  for (const auto& e : std::filesystem::recursive_directory_iterator(out))  // no temporary files left
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
}

TEST_CASE("the real bodytrack frame: automatic initialisation and a fit; the model's silhouettes overlap the masks") {
  const std::filesystem::path rel = "bodytrack-sequenceB/sequenceB_1";
  if (!test::have_data(rel / "CALIB" / "Camera1.cal")) return;
  const auto out = test::scratch_dir("run-bodytrack");
  REQUIRE(run(fmt::format("--config {} --dataset {} --out {}", (test::config_dir() / "bodytrack" / "fit.toml").string(),
                          (test::data_dir() / rel).string(), out.string())) == 0);
  const std::string m = slurp(out / "metrics.json");
  const double iou = json_number(m, "mean_silhouette_iou");
  MESSAGE("bodytrack sequenceB_1, HS-APF fit: mean silhouette IoU " << iou);
  CHECK(iou >= 0.6);
  CHECK(!cv::imread((out / "overlays" / "00000_CAM3.png").string()).empty());
}

TEST_CASE("mocap-bench likelihood measures each body against the reference, super-ellipsoids included") {
  const auto dir = test::scratch_dir("bench");
  const auto bodies = test::config_dir() / "body";
  // The bodytrack body comes from the real sequence's BodyShapeParameters.txt, when it is there.
  const bool bodytrack = test::have_data("bodytrack-sequenceB/sequenceB_1/BodyShapeParameters.txt");
  const std::string cmd = fmt::format(
      "{} likelihood --json --poses 64 --reference-poses 8 --seconds 0.05 --body {} --body {} {} > {} 2> {}",
      (test::bin_dir() / "mocap-bench").string(), (bodies / "default.toml").string(),
      (bodies / "superellipsoid.toml").string(),
      bodytrack ? "--bodytrack " + (test::data_dir() / "bodytrack-sequenceB" / "sequenceB_1").string() : std::string(),
      (dir / "bench.json").string(), (dir / "bench.log").string());
  const int rc = std::system(cmd.c_str());
  REQUIRE(WIFEXITED(rc));
  CHECK(WEXITSTATUS(rc) == 0);  // 3 would mean counts differ from the reference
  const std::string j = slurp(dir / "bench.json");
  const auto parsed = nlohmann::json::parse(j);
  const auto& results = parsed.at("results");
  CHECK(results.size() == (bodytrack ? 12u : 8u));  // bodies x 2 voxel sizes x 1 and 2 threads
  std::set<std::string> bodies_seen;
  for (const auto& r : results) {
    bodies_seen.insert(r.at("body").get<std::string>());
    CHECK(r.at("counts_match").get<bool>());
    for (const char* key : {"voxel_size_m", "threads", "evals_per_s", "reference_evals_per_s", "speedup_vs_reference"})
      CHECK(r.contains(key));
    CHECK(r.at("evals_per_s").get<double>() > 0);
  }
  CHECK(bodies_seen.count("default") == 1);
  CHECK(bodies_seen.count("superellipsoid") == 1);
  if (bodytrack) CHECK(bodies_seen.count("bodytrack") == 1);
}

TEST_CASE("metrics.json with hostile names (quotes, backslashes, UTF-8, control bytes) is valid JSON") {
  const auto dir = test::scratch_dir("hostile-metrics");
  tools::RunMetrics m;
  m.filter = "a\"b\\c";
  m.frames = 3;
  m.fps = 12.5;
  m.mean_joint_error_mm = 41.25;
  m.std_joint_error_mm = 3.5;
  m.per_joint_error_mm = {{"pelvis", 10.0}, {"thorax", 20.0}};
  m.frame_joint_error_mm = {40.0, 41.0, 42.75};
  m.silhouette_iou = {{"C\"1", 0.8593}, {"back\\slash", 0.5}, {"caméra ü", 0.25}, {"tab\tctl\x01", 0.125}};
  m.mean_silhouette_iou = 0.4336;
  m.seconds.track = 1.5;
  m.write(dir / "metrics.json");
  // Read back by nlohmann::json directly (another reader than RunMetrics::read) and by RunMetrics.
  std::ifstream in(dir / "metrics.json");
  const auto j = nlohmann::json::parse(in);
  CHECK(j["filter"] == "a\"b\\c");
  CHECK(j["silhouette_iou"]["C\"1"].get<double>() == doctest::Approx(0.8593));
  CHECK(j["silhouette_iou"]["caméra ü"].get<double>() == doctest::Approx(0.25));
  CHECK(j["silhouette_iou"].contains("tab\tctl\x01"));
  const tools::RunMetrics r = tools::RunMetrics::read(dir / "metrics.json");
  CHECK(r.filter == m.filter);
  CHECK(r.silhouette_iou == m.silhouette_iou);
  CHECK(r.frame_joint_error_mm == m.frame_joint_error_mm);
  CHECK(*r.mean_joint_error_mm == doctest::Approx(41.25));
  CHECK_FALSE(r.mean_angle_error_deg.has_value());
  // Python's json module, when the machine has Python.
  if (std::system("command -v python3 > /dev/null 2>&1") == 0) {
    std::ofstream(dir / "check.py") << "import json, sys\n"
                                       "m = json.load(open(sys.argv[1], encoding='utf-8'))\n"
                                       "ok = m['silhouette_iou']['C\"1'] == 0.8593 and m['filter'] == 'a\"b\\\\c'\n"
                                       "ok = ok and m['silhouette_iou']['caméra ü'] == 0.25 and 'tab\\tctl\\x01' in m['silhouette_iou']\n"
                                       "sys.exit(0 if ok else 1)\n";
    const std::string py = fmt::format("python3 {} {}", (dir / "check.py").string(), (dir / "metrics.json").string());
    CHECK(std::system(py.c_str()) == 0);
  } else {
    MESSAGE("python3 not found: the Python reader check is skipped");
  }
  // A truncated file is refused with a message that names it.
  std::ofstream(dir / "cut.json") << "{\n  \"filter\": \"apf\",\n";
  CHECK_THROWS_WITH(tools::RunMetrics::read(dir / "cut.json"), doctest::Contains("cut.json"));
}

namespace {

bool have_blender() { return std::system("command -v blender > /dev/null 2>&1") == 0; }

// Bone heads and tails per frame, as the Blender script wrote them: frame -> bone -> (head, tail).
using BlenderBones = std::vector<std::map<std::string, std::pair<Eigen::Vector3d, Eigen::Vector3d>>>;

BlenderBones blender_import(const std::string& kind, const std::filesystem::path& file, const std::filesystem::path& dir,
                            double& worst_step, std::string& worst_curve, const std::string& extra = "") {
  const auto script = std::filesystem::path(MOCAP_TEST_SOURCE_DIR) / "tools" / "blender" / "import_motion.py";
  const std::string cmd = fmt::format("blender -b --factory-startup --python-exit-code 1 --python {} -- {} {} {} {} {} > {} 2>&1",
                                      script.string(), kind, file.string(), (dir / "bones.csv").string(),
                                      (dir / "jumps.txt").string(), extra, (dir / "blender.log").string());
  const int rc = std::system(cmd.c_str());
  if (rc != 0) MESSAGE("Blender said:\n" << slurp(dir / "blender.log"));
  REQUIRE(rc == 0);
  BlenderBones out;
  std::ifstream in(dir / "bones.csv");
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string cell;
    std::vector<std::string> f;
    while (std::getline(ls, cell, ',')) f.push_back(cell);
    REQUIRE(f.size() == 8);
    const auto frame = std::size_t(std::stoi(f[0]));
    if (out.size() <= frame) out.resize(frame + 1);
    out[frame][f[1]] = {Eigen::Vector3d(std::stod(f[2]), std::stod(f[3]), std::stod(f[4])),
                        Eigen::Vector3d(std::stod(f[5]), std::stod(f[6]), std::stod(f[7]))};
  }
  std::ifstream j(dir / "jumps.txt");
  j >> worst_step >> worst_curve;
  return out;
}

// Where each HumanEva joint is on mocap's skeleton in Blender: a bone's head, or a leaf bone's
// tail (the BVH End Site).
struct JointOnBone {
  const char* bone;
  bool tail;
};
constexpr JointOnBone kMocapBones[15] = {
    {"pelvis", false},     {"head", false},      {"head", true},       {"l_upperarm", false}, {"l_forearm", false},
    {"l_forearm", true},   {"r_upperarm", false}, {"r_forearm", false}, {"r_forearm", true},   {"l_thigh", false},
    {"l_shin", false},     {"l_shin", true},     {"r_thigh", false},   {"r_shin", false},     {"r_shin", true}};

// The largest frame-to-frame change of any rotational DoF of a motion, in degrees.
double largest_step_deg(const std::vector<Eigen::VectorXd>& poses) {
  double worst = 0;
  for (std::size_t f = 1; f < poses.size(); ++f)
    for (int d = 0; d < body().dof_count(); ++d)
      if (body().dofs()[std::size_t(d)].rotational())
        worst = std::max(worst, std::abs(poses[f][d] - poses[f - 1][d]) * 180 / std::numbers::pi);
  return worst;
}

}  // namespace

TEST_CASE("Blender's stock BVH importer reads motion.bvh: every joint in every frame on joints.csv, no rotation jumps") {
  if (!have_blender()) {
    MESSAGE("SKIPPED: blender not found (scripts/setup.sh installs Debian's blender)");
    return;
  }
  const auto out = test::scratch_dir("blender-bvh");
  REQUIRE(run(fmt::format("--dataset {} --filter hsapf --out {}", dataset().string(), (out / "run").string())) == 0);
  double worst = 0;
  std::string curve;
  const BlenderBones bones = blender_import("bvh", out / "run" / "motion.bvh", out, worst, curve);
  const auto joints = read_joints_csv(out / "run" / "joints.csv", kFrames);
  REQUIRE(bones.size() == std::size_t(kFrames));
  double largest = 0;
  for (int f = 0; f < kFrames; ++f)
    for (std::size_t j = 0; j < 15; ++j) {
      const auto& b = bones[std::size_t(f)].at(kMocapBones[j].bone);
      const Eigen::Vector3d p = kMocapBones[j].tail ? b.second : b.first;
      largest = std::max(largest, (p - joints[std::size_t(f)][j]).norm());
    }
  MESSAGE("Blender's joints against joints.csv: largest distance " << largest * 1000 << " mm over " << kFrames
                                                                   << " frames x 15 joints");
  CHECK(largest < 0.001);  // 1 mm
  // Blender's Euler curves step no more than mocap's own angles do (no flips, no wrap-around).
  const double own = largest_step_deg(read_poses_csv(out / "run" / "poses.csv", body(), kFrames));
  MESSAGE("largest rotation step: Blender " << worst << " deg (" << curve << "), the motion itself " << own << " deg");
  CHECK(worst <= own + 0.01);
}

TEST_CASE("motion.bvh with MotionBuilder names: mocap-synth retargets it onto the same body") {
  const auto out = test::scratch_dir("bvh-cmu-synth");
  std::ofstream(out / "run.toml") << fmt::format("[filter]\ntype = \"hsapf\"\n\n[dataset]\npath = \"{}\"\n\n[output]\n"
                                                 "bvh_names = \"cmu\"\noverlay_every = 0\n",
                                                 dataset().string());
  REQUIRE(run(fmt::format("--config {} --out {}", (out / "run.toml").string(), (out / "run").string())) == 0);
  const std::string cmd = fmt::format("{} --bvh {} --bvh-fps 25 --unit-scale 1 --frames 3 --out {} > {} 2>&1",
                                      (test::bin_dir() / "mocap-synth").string(), (out / "run" / "motion.bvh").string(),
                                      (out / "synth").string(), (out / "synth.log").string());
  REQUIRE(std::system(cmd.c_str()) == 0);
  const std::string log = slurp(out / "synth.log");
  const auto at = log.find("mean joint residual ");
  REQUIRE(at != std::string::npos);
  const double residual = std::atof(log.c_str() + at + 20);
  MESSAGE("mocap-synth: mean joint residual " << residual << " mm");
  CHECK(residual < 5.0);
}

TEST_CASE("Blender's glTF importer reads motion.glb: every joint in every frame on joints.csv") {
  if (!have_blender()) {
    MESSAGE("SKIPPED: blender not found (scripts/setup.sh installs Debian's blender)");
    return;
  }
  const auto out = test::scratch_dir("blender-glb");
  REQUIRE(run(fmt::format("--dataset {} --filter apf --out {}", dataset().string(), (out / "run").string())) == 0);
  double worst = 0;
  std::string curve;
  const int fps = 25;  // the test dataset's
  const BlenderBones nodes =
      blender_import("glb", out / "run" / "motion.glb", out, worst, curve, fmt::format("{} {}", fps, kFrames));
  const auto joints = read_joints_csv(out / "run" / "joints.csv", kFrames);
  // glTF nodes: the links, and "<link>_end" at the joint sites away from a link's origin.
  const char* node[15] = {"pelvis",     "torso_end",     "head_end", "l_upperarm", "l_forearm",
                          "l_forearm_end", "r_upperarm", "r_forearm", "r_forearm_end", "l_thigh",
                          "l_shin",     "l_shin_end",    "r_thigh",  "r_shin",     "r_shin_end"};
  REQUIRE(nodes.size() == std::size_t(kFrames));
  double largest = 0;
  for (int f = 0; f < kFrames; ++f)
    for (std::size_t j = 0; j < 15; ++j)
      largest = std::max(largest, (nodes[std::size_t(f)].at(node[j]).first - joints[std::size_t(f)][j]).norm());
  MESSAGE("Blender's glTF joints against joints.csv: largest distance " << largest * 1000 << " mm");
  CHECK(largest < 0.001);
}
