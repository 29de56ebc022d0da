// mocap-synth: Embree masks against the brute-force ray sampler, same seed same bytes (on 1
// and 2 threads), the dataset it writes as the reader sees it, rigs, and bad input.
#include "mocap/pipeline/render.h"
#include "mocap/pipeline/scene.h"
#include "mocap/pipeline/synth.h"
#include "mocap/dataset.h"
#include "mocap/error.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include <fstream>
#include <map>
#include <sstream>

using namespace mocap;

namespace {

const BodyModel& body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::map<std::string, std::string> tree(const std::filesystem::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[std::filesystem::relative(e.path(), dir).string()] = slurp(e.path());
  return files;
}

int run(const std::string& args, const char* log = "synth.log") {
  const std::string cmd = (test::bin_dir() / "mocap-synth").string() + " " + args + " > " + log + " 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace

TEST_CASE("Embree masks agree with the brute-force pixel-ray sampler") {
  const auto cams = pipeline::room_rig();
  pipeline::RenderOptions ro;
  ro.noise_sigma = 0;
  const pipeline::SubjectRenderer renderer(cams, ro);
  std::int64_t agree = 0, total = 0, fg_union = 0, fg_both = 0;
  // Under the sanitizers the last subject only (the widest exponents: every path of both).
  for (int k = test::kSanitized ? 2 : 0; k < 3; ++k) {
    // Other exponents than the model's (0.85 to 1.15 here, up to 1.4 for one): the general path.
    BodyModel subject = body().varied(std::uint64_t(40 + k), k == 2 ? 0.4 : 0.15, false);
    const Eigen::VectorXd q = pipeline::walking_motion(body(), 7 * k);
    const auto fast = renderer.render(subject, q, 1, k);
    const auto ref = pipeline::render_masks(subject, q, cams);
    for (std::size_t c = 0; c < cams.size(); ++c)
      for (int v = 0; v < cams[c].height; ++v)
        for (int u = 0; u < cams[c].width; ++u) {
          const bool a = fast.masks[c].at<std::uint8_t>(v, u) != 0, b = ref[c].at<std::uint8_t>(v, u) != 0;
          agree += a == b;
          ++total;
          fg_union += a || b;
          fg_both += a && b;
        }
  }
  const double pixels = double(agree) / double(total), iou = double(fg_both) / double(fg_union);
  MESSAGE("masks: " << 100 * pixels << "% of pixels agree; foreground IoU " << iou << " over " << fg_union
                    << " pixels");
  CHECK(pixels >= 0.995);
  CHECK(iou >= 0.99);
  CHECK(fg_union > 20000);  // the subject is in view
}

TEST_CASE("images: the subject stands out of the background, the noise is seeded") {
  const auto cams = pipeline::room_rig();
  const pipeline::SubjectRenderer renderer(cams);
  const Eigen::VectorXd q = pipeline::walking_motion(body(), 3);
  const auto a = renderer.render(body(), q, 5, 3), b = renderer.render(body(), q, 5, 3),
             c = renderer.render(body(), q, 6, 3);
  for (std::size_t i = 0; i < cams.size(); ++i) {
    CHECK(cv::norm(a.images[i], b.images[i], cv::NORM_INF) == 0);
    CHECK(cv::norm(a.images[i], c.images[i], cv::NORM_INF) > 0);
    // Against the empty room: the image differs where the mask is, and only a little elsewhere.
    cv::Mat diff;
    cv::absdiff(a.images[i], renderer.background(int(i)), diff);
    const double inside = cv::mean(diff, a.masks[i])[0];
    cv::Mat outside_mask = 255 - a.masks[i];
    const double outside = cv::mean(diff, outside_mask)[0];
    CHECK(inside > 20);
    CHECK(outside < 4);
  }
}

TEST_CASE("same seed, same bytes, on 1 and 2 threads; another seed differs") {
  const auto d = test::scratch_dir("synth-bytes");
  pipeline::SynthOptions o;
  o.demo = true;
  o.frames = 2;
  o.seed = 9;
  o.noise.drop = 0.1;
  o.render.threads = 1;
  o.out = d / "one";
  pipeline::make_dataset(o);
  o.render.threads = 2;
  o.out = d / "two";
  pipeline::make_dataset(o);
  o.seed = 10;
  o.out = d / "other";
  pipeline::make_dataset(o);
  const auto one = tree(d / "one"), two = tree(d / "two"), other = tree(d / "other");
  REQUIRE(one.size() > 30);  // 5 background plates, 2 frames of images and masks, per camera
  CHECK(one.size() == two.size());
  int same = 0;
  for (const auto& [name, bytes] : one) {
    REQUIRE(two.count(name));
    // The dataset's name is the folder's name; everything else is equal byte for byte.
    if (name != "dataset.toml") same += bytes == two.at(name);
  }
  CHECK(same == int(one.size()) - 1);
  // The noise (and which frames drop) follows the seed: images both seeds wrote differ.
  int images = 0, differ = 0;
  for (const auto& [name, bytes] : one)
    if (name.starts_with("images/") && other.count(name)) {
      ++images;
      differ += bytes != other.at(name);
    }
  CHECK(images > 0);
  CHECK(differ == images);
}

TEST_CASE("the dataset written reads back: cameras, frames, ground truth inside the masks") {
  const auto d = test::scratch_dir("synth-read");
  pipeline::SynthOptions o;
  o.demo = true;
  o.frames = 6;
  o.out = d / "walk";
  const auto s = pipeline::make_dataset(o);
  CHECK(s.frames == 6);
  const Dataset ds = Dataset::load(o.out);
  CHECK(ds.frames == 6);
  REQUIRE(ds.cameras.size() == 4);
  REQUIRE(ds.body);
  const BodyModel fitted = BodyModel::load(*ds.body);
  const auto joints = read_joints_csv(*ds.joints, 6);
  const auto angles = read_poses_csv(*ds.angles, fitted, 6);
  CHECK(read_poses_csv(*ds.initial_pose, fitted, 1)[0].isApprox(angles[0], 1e-5));
  int inside = 0, tested = 0;
  for (int f = 0; f < 6; ++f)
    for (std::size_t c = 0; c < ds.cameras.size(); ++c) {
      const cv::Mat m = cv::imread(ds.mask_path(int(c), f).string(), cv::IMREAD_GRAYSCALE);
      REQUIRE(!m.empty());
      CHECK(m.cols == 640);
      CHECK(!cv::imread(ds.image_path(int(c), f).string(), cv::IMREAD_GRAYSCALE).empty());
      for (const int j : {0, 1, 10, 13}) {  // pelvis, thorax, knees: inside the body
        const Eigen::Vector2d px = ds.cameras[c].camera.project(joints[std::size_t(f)][std::size_t(j)]);
        ++tested;
        inside += m.at<std::uint8_t>(int(std::lround(px.y())), int(std::lround(px.x()))) != 0;
      }
      // The ground-truth angles pose the fitted body onto the ground-truth joints.
      const auto fk = fitted.joint_positions(angles[std::size_t(f)]);
      CHECK((fk[0] - joints[std::size_t(f)][0]).norm() < 1e-3);
    }
  CHECK(inside >= tested - 2);  // (the calibration error and mask noise may move a joint off by a pixel)
  CHECK(ds.cameras[0].background.size() == 5);
}

TEST_CASE("rigs: TOML cameras by look-at or calibration file, a dataset's cameras; errors name the key") {
  const auto d = test::scratch_dir("synth-rig");
  write_opencv_camera(pipeline::room_rig()[1], d / "c2.yml");
  std::ofstream(d / "rig.toml")
      << "[[camera]]\nname = \"top\"\nposition = [0, -3, 3]\ntarget = [0, 0, 1]\nfocal = 500\n"
         "size = [320, 240]\ndistortion = [-0.1, 0, 0, 0, 0]\n\n[[camera]]\nname = \"side\"\n"
         "calibration = \"c2.yml\"\n";
  const auto cams = pipeline::load_rig(d / "rig.toml");
  REQUIRE(cams.size() == 2);
  CHECK(cams[0].width == 320);
  CHECK(cams[0].kc[0] == -0.1);
  CHECK((cams[0].centre() - Eigen::Vector3d(0, -3, 3)).norm() < 1e-9);
  CHECK(cams[1].name == "side");
  CHECK((cams[1].centre() - pipeline::room_rig()[1].centre()).norm() < 1e-9);
  std::ofstream(d / "bad.toml")
      << "[[camera]]\nname = \"x\"\nposition = [0, -3, 3]\ntarget = [0, 0, 1]\nsize = [320, 240]\n";
  CHECK_THROWS_WITH_AS(pipeline::load_rig(d / "bad.toml"), doctest::Contains("bad.toml:1:1: key 'camera[0].focal'"),
                       Error);
  std::ofstream(d / "bad2.toml")
      << "[[camera]]\nname = \"x\"\nposition = [0, -3, 3]\ntarget = [0, 0, 1]\nfocal = 5\nsize = [3]\n";
  CHECK_THROWS_WITH_AS(pipeline::load_rig(d / "bad2.toml"), doctest::Contains("size"), Error);
  // The rig of an existing dataset.
  pipeline::SynthOptions o;
  o.demo = true;
  o.frames = 1;
  o.rig = d / "rig.toml";
  o.out = d / "ds";
  o.background_frames = 0;
  pipeline::make_dataset(o);
  const auto again = pipeline::load_rig(d / "ds");
  REQUIRE(again.size() == 2);
  CHECK(again[0].width == 320);
}

TEST_CASE("mocap-synth as a user runs it: demo, help, progress, errors leave no output") {
  const auto d = test::scratch_dir("synth-cli");
  REQUIRE(run(fmt::format("--demo --out {} --frames 3 --seed 4", (d / "demo").string())) == 0);
  CHECK(slurp("synth.log").find("render   3/3") != std::string::npos);  // piped: plain lines
  CHECK(slurp("synth.log").find('\r') == std::string::npos);
  CHECK(slurp("synth.log").find("ms a frame") != std::string::npos);
  CHECK(Dataset::load(d / "demo").frames == 3);
  // Refuses to overwrite; --force replaces.
  CHECK(run(fmt::format("--demo --out {} --frames 2", (d / "demo").string())) == 1);
  CHECK(slurp("synth.log").find("exists and is not empty") != std::string::npos);
  CHECK(Dataset::load(d / "demo").frames == 3);
  CHECK(run(fmt::format("--demo --out {} --frames 2 --force", (d / "demo").string())) == 0);
  CHECK(Dataset::load(d / "demo").frames == 2);
  CHECK(run("--help") == 0);
  CHECK(slurp("synth.log").find("--bvh") != std::string::npos);
  CHECK(run("--demo") == 1);  // no --out
  CHECK(run(fmt::format("--out {}", (d / "x").string())) == 1);
  CHECK(slurp("synth.log").find("either a BVH file") != std::string::npos);
  std::ofstream(d / "noise.toml") << "[noise]\nholes_per_mpx = -3\n";
  CHECK(run(fmt::format("--demo --out {} --noise {}", (d / "n").string(), (d / "noise.toml").string())) == 1);
  CHECK(slurp("synth.log").find("noise.toml:2:17: key 'noise.holes_per_mpx'") != std::string::npos);
  std::ofstream(d / "cut.bvh")
      << "HIERARCHY\nROOT hip\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n}\n"
         "MOTION\nFrames: 3\nFrame Time: 0.1\n0 0 0\n1 1\n";
  CHECK(run(fmt::format("--bvh {} --out {}", (d / "cut.bvh").string(), (d / "cut").string())) == 1);
  CHECK(slurp("synth.log").find("cut.bvh") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(d / "cut"));
  CHECK_FALSE(std::filesystem::exists(d / "n"));
  for (const auto& e : std::filesystem::directory_iterator(d))  // no partial folders left behind
    CHECK(e.path().filename().string().find(".partial") == std::string::npos);
}

TEST_CASE("CMU 02_01 through mocap-synth: retargeted, rendered, read back") {
  if (!test::have_data("mocap/cmu/02_01.bvh")) return;
  const auto d = test::scratch_dir("synth-cmu");
  const int frames = test::kSanitized ? 4 : 12;
  REQUIRE(run(fmt::format("--bvh {} --bvh-fps 120 --fps 60 --frames {} --out {} --no-images",
                          (test::data_dir() / "mocap/cmu/02_01.bvh").string(), frames, (d / "walk").string())) == 0);
  const std::string log = slurp("synth.log");
  MESSAGE(log);
  CHECK(log.find("mean joint residual") != std::string::npos);
  const Dataset ds = Dataset::load(d / "walk");
  CHECK(ds.frames == frames);
  CHECK(ds.fps == 60);
  // The walk travels along x, centred: the volume holds it and stands on the floor.
  CHECK(ds.volume_min.z() == 0.0);
  const auto joints = read_joints_csv(*ds.joints, frames);
  // At about 1.2 m/s: 0.2 s (12 frames) travel well over 0.15 m.
  CHECK((joints.back()[0] - joints.front()[0]).head<2>().norm() > 0.15 * (frames - 1) / 11.0);
}
