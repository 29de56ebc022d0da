// What mocap-run writes, read by the field's own programs: metrics.json by a JSON library and
// Python, motion.bvh and motion.glb by Blender's stock importers, motion.bvh by mocap-synth.
#include "mocap/pipeline/run_metrics.h"
#include "mocap/pipeline/scene.h"
#include "mocap/bvh.h"
#include "mocap/camera.h"
#include "mocap/dataset.h"
#include "support/test_paths.h"
#include "tools/run_fixture.h"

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
using namespace mocap::test_run;

TEST_CASE("metrics.json with hostile names (quotes, backslashes, UTF-8, control bytes) is valid JSON") {
  const auto dir = test::scratch_dir("hostile-metrics");
  pipeline::RunMetrics m;
  m.filter = "a\"b\\c";
  m.frames = 3;
  m.fps = 12.5;
  m.mean_joint_error_mm = 41.25;
  m.std_joint_error_mm = 3.5;
  m.per_joint_error_mm = {{"pelvis", 10.0}, {"thorax", 20.0}};
  m.frame_joint_error_mm = {40.0, 41.0, 42.75};
  m.silhouette_iou = {{"C\"1", 0.8593}, {"back\\slash", 0.5}, {"caméra ü", 0.25}, {"tab\tctl\x01", 0.125}};
  m.mean_silhouette_iou = 0.4336;
  m.frame_silhouette_iou = {{0, 0.41, 0.38}, {10, 0.5, 0.45}};
  m.seconds.track = 1.5;
  m.write(dir / "metrics.json");
  // Read back by nlohmann::json directly (another reader than RunMetrics::read) and by RunMetrics.
  std::ifstream in(dir / "metrics.json");
  const auto j = nlohmann::json::parse(in);
  CHECK(j["filter"] == "a\"b\\c");
  CHECK(j["silhouette_iou"]["C\"1"].get<double>() == doctest::Approx(0.8593));
  CHECK(j["silhouette_iou"]["caméra ü"].get<double>() == doctest::Approx(0.25));
  CHECK(j["silhouette_iou"].contains("tab\tctl\x01"));
  const pipeline::RunMetrics r = pipeline::RunMetrics::read(dir / "metrics.json");
  CHECK(r.filter == m.filter);
  CHECK(r.silhouette_iou == m.silhouette_iou);
  CHECK(r.frame_joint_error_mm == m.frame_joint_error_mm);
  CHECK(j["frame_silhouette_iou"]["frame"] == nlohmann::json::array({0, 10}));
  CHECK(j["frame_silhouette_iou"]["model"][1].get<double>() == doctest::Approx(0.5));
  CHECK(j["frame_silhouette_iou"]["hull"][0].get<double>() == doctest::Approx(0.38));
  REQUIRE(r.frame_silhouette_iou.size() == 2);
  CHECK(r.frame_silhouette_iou[1].frame == 10);
  CHECK(r.frame_silhouette_iou[1].hull == doctest::Approx(0.45));
  CHECK(*r.mean_joint_error_mm == doctest::Approx(41.25));
  CHECK_FALSE(r.mean_angle_error_deg.has_value());
  // Python's json module, when the machine has Python.
  if (std::system("command -v python3 > /dev/null 2>&1") == 0) {
    std::ofstream(dir / "check.py")
        << "import json, sys\n"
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
  CHECK_THROWS_WITH(pipeline::RunMetrics::read(dir / "cut.json"), doctest::Contains("cut.json"));
}

namespace {

bool have_blender() { return std::system("command -v blender > /dev/null 2>&1") == 0; }

// Bone heads and tails per frame, as the Blender script wrote them: frame -> bone -> (head, tail).
using BlenderBones = std::vector<std::map<std::string, std::pair<Eigen::Vector3d, Eigen::Vector3d>>>;

BlenderBones blender_import(const std::string& kind, const std::filesystem::path& file,
                            const std::filesystem::path& dir, double& worst_step, std::string& worst_curve,
                            const std::string& extra = "") {
  const auto script = std::filesystem::path(MOCAP_TEST_SOURCE_DIR) / "tools" / "blender" / "import_motion.py";
  const std::string cmd =
      fmt::format("blender -b --factory-startup --python-exit-code 1 --python {} -- {} {} {} {} {} > {} 2>&1",
                  script.string(), kind, file.string(), (dir / "bones.csv").string(), (dir / "jumps.txt").string(),
                  extra, (dir / "blender.log").string());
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
    {"pelvis", false},   {"head", false},       {"head", true},       {"l_upperarm", false}, {"l_forearm", false},
    {"l_forearm", true}, {"r_upperarm", false}, {"r_forearm", false}, {"r_forearm", true},   {"l_thigh", false},
    {"l_shin", false},   {"l_shin", true},      {"r_thigh", false},   {"r_shin", false},     {"r_shin", true}};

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

TEST_CASE(
    "Blender's stock BVH importer reads motion.bvh: every joint in every frame on joints.csv, no rotation jumps") {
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
  // Blender's Euler curves step about as much as mocap's own angles do: no flips, no
  // wrap-around (a flip or a wrap steps by tens of degrees or more). A joint's Euler angles in
  // the BVH's channel order are not its DoFs one by one, so a step may exceed the DoFs' largest
  // by a little.
  const double own = largest_step_deg(read_poses_csv(out / "run" / "poses.csv", body(), kFrames));
  MESSAGE("largest rotation step: Blender " << worst << " deg (" << curve << "), the motion itself " << own << " deg");
  CHECK(worst <= 1.1 * own + 0.5);
}

TEST_CASE("motion.bvh with MotionBuilder names: mocap-synth retargets it onto the same body") {
  const auto out = test::scratch_dir("bvh-cmu-synth");
  std::ofstream(out / "run.toml") << fmt::format(
      "[filter]\ntype = \"hsapf\"\n\n[dataset]\npath = \"{}\"\n\n[output]\n"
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
  const char* node[15] = {"pelvis",        "torso_end",  "head_end",  "l_upperarm",    "l_forearm",
                          "l_forearm_end", "r_upperarm", "r_forearm", "r_forearm_end", "l_thigh",
                          "l_shin",        "l_shin_end", "r_thigh",   "r_shin",        "r_shin_end"};
  REQUIRE(nodes.size() == std::size_t(kFrames));
  double largest = 0;
  for (int f = 0; f < kFrames; ++f)
    for (std::size_t j = 0; j < 15; ++j)
      largest = std::max(largest, (nodes[std::size_t(f)].at(node[j]).first - joints[std::size_t(f)][j]).norm());
  MESSAGE("Blender's glTF joints against joints.csv: largest distance " << largest * 1000 << " mm");
  CHECK(largest < 0.001);
}
