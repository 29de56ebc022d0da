// mocap-run as a user runs it: on a dataset folder (rendered masks of a walking subject with
// ground truth), with each tracker, a missing frame of one camera, and bad input.
#include "mocap/pipeline/run_metrics.h"
#include "mocap/pipeline/scene.h"
#include "mocap/bvh.h"
#include "mocap/camera.h"
#include "mocap/dataset.h"
#include "mocap/trc.h"
#include "support/test_paths.h"
#include "tools/run_fixture.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdlib>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

using namespace mocap;
using namespace mocap::test_run;

TEST_CASE("swapping trackers is one argument; each writes poses, joints and metrics") {
  for (const char* f : {"spf", "apf", "hsapf"}) {
    const auto out = test::scratch_dir(std::string("run-out-") + f);
    // SPF's run keeps full-size overlays; the others are written at half size.
    const std::string scale = std::string(f) == "spf" ? "" : " --set output.overlay_scale=0.5";
    REQUIRE(run(fmt::format("--dataset {} --filter {} --out {} --threads 2{}", dataset().string(), f, out.string(),
                            scale)) == 0);
    const std::string m = slurp(out / "metrics.json");
    const double mu = json_number(m, "mean_joint_error_mm");
    MESSAGE(std::string(f) << ": mean joint error " << mu << " mm, mean angle error "
                           << json_number(m, "mean_angle_error_deg") << " deg, " << json_number(m, "fps")
                           << " frames/s");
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
    CHECK(cv::imread((out / "trajectory.png").string()).size() == cv::Size(1200, 800));
    const Camera c1 = Dataset::load(dataset()).cameras[0].camera;
    const cv::Size full(c1.width, c1.height);
    CHECK(cv::imread((out / "overlays" / "00000_C1.png").string()).size() ==
          (scale.empty() ? full : cv::Size(full.width / 2, full.height / 2)));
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
  if (j.contains("calibration")) j["calibration"].erase("seconds");  // the default subject calibration's
  return j.dump(1);
}
}  // namespace

TEST_CASE("the same seed gives byte-identical outputs on 1 and 2 threads") {
  const auto d = test::scratch_dir("run-threads");
  for (const char* f : {"hsapf", "apf"}) {
    // HS-APF's runs calibrate the subject first (one round), so that the calibration is checked too.
    const auto calib = std::string(f) == "hsapf" ? Calibration::as_default : Calibration::off;
    const std::string rounds = calib == Calibration::off ? "" : " --set body.calibration_rounds=1";
    REQUIRE(run(fmt::format("--dataset {} --filter {} --seed 7 --threads 1 --out {}{}", dataset().string(), f,
                            (d / f / "one").string(), rounds),
                calib) == 0);
    REQUIRE(run(fmt::format("--dataset {} --filter {} --seed 7 --threads 2 --out {}{}", dataset().string(), f,
                            (d / f / "two").string(), rounds),
                calib) == 0);
    for (const char* file : {"poses.csv", "joints.csv", "motion.bvh", "angles.png", "overlays/00000_C2.png"}) {
      const std::string a = slurp(d / f / "one" / file), b = slurp(d / f / "two" / file);
      CHECK(!a.empty());
      CHECK_MESSAGE(a == b, f << " " << file);
    }
    CHECK(without_timings(slurp(d / f / "one" / "metrics.json")) ==
          without_timings(slurp(d / f / "two" / "metrics.json")));
    // Another seed, another run: APF's (the seed reaches every tracker the same way; HS-APF's
    // calibrated run is left out, for time).
    if (calib != Calibration::off) continue;
    REQUIRE(run(fmt::format("--dataset {} --filter {} --seed 8 --threads 2 --out {}", dataset().string(), f,
                            (d / f / "other").string())) == 0);
    CHECK(slurp(d / f / "one" / "poses.csv") != slurp(d / f / "other" / "poses.csv"));
  }
}

// Runs mocap-run with d/slow.toml into `out`, its log in d/log, and sends SIGINT once the file
// `when` exists (polled every 50 ms; if the run ends first, no signal), or after 1.5 s when
// `when` is empty. Returns the exit code.
static int interrupted_run(const std::filesystem::path& d, const std::filesystem::path& out,
                           const std::filesystem::path& when = {}) {
  const std::string wait =
      when.empty() ? std::string("sleep 1.5")
                   : fmt::format("until [ -e {} ] || ! kill -0 $pid 2>/dev/null; do sleep 0.05; done", when.string());
  const std::string cmd = fmt::format(
      "{} --config {} --dataset {} --out {} --threads 1 > {} 2>&1 & pid=$!; {}; "
      "kill -INT $pid 2>/dev/null; wait $pid",
      (test::bin_dir() / "mocap-run").string(), (d / "slow.toml").string(), dataset().string(), out.string(),
      (d / "log").string(), wait);
  const int rc = std::system(("bash -c '" + cmd + "'").c_str());
  REQUIRE(WIFEXITED(rc));
  return WEXITSTATUS(rc);
}

TEST_CASE("SIGINT stops a run within a filter step: exit 130, every file valid for the frames done") {
  const auto d = test::scratch_dir("run-sigint");
  // 100 filter steps on each frame (no subject calibration: the frames are stopped). The signal
  // goes once frame 0's last overlay is written, so it reaches the run during frame 1 (or just
  // before it), which then stops at its next filter step instead of finishing the frame.
  constexpr int kSteps = 100;
  std::ofstream(d / "slow.toml") << "[run]\niterations = " << kSteps
                                 << "\n[filter]\ntype = \"hsapf\"\n[body]\ncalibrate = false\n";
  const auto out = d / "out";
  CHECK(interrupted_run(d, out, out / "overlays" / "00000_C4.png") == 130);
  const std::string m = slurp(out / "metrics.json");
  CHECK(m.find("\"interrupted\": true") != std::string::npos);
  // Frame 0 done and written; frame 1 abandoned part-way (or before its first step), not written.
  CHECK(json_number(m, "frames") == 1);
  const double steps = json_number(m, "filter_steps");
  CHECK(steps >= kSteps);
  CHECK(steps < 2 * kSteps);
  CHECK(read_poses_csv(out / "poses.csv", body(), 1).size() == 1);
  CHECK(read_joints_csv(out / "joints.csv", 1).size() == 1);
  BvhReadOptions keep;
  keep.skip_tpose = false;
  CHECK(read_bvh(out / "motion.bvh", keep).frames() == 1);
  CHECK(read_trc(out / "joints.trc").frames() == 1);
  for (const auto& e : std::filesystem::recursive_directory_iterator(out))  // no temporary files left
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
}

TEST_CASE("SIGINT during the subject calibration: exit 130, nothing written, and says so") {
  const auto d = test::scratch_dir("run-sigint-calibration");
  // 400 filter steps on each of the calibration's frames: still calibrating after 1.5 s.
  std::ofstream(d / "slow.toml") << "[run]\niterations = 400\n[filter]\ntype = \"hsapf\"\n";
  const auto out = d / "out";
  CHECK(interrupted_run(d, out) == 130);
  const std::string log = slurp(d / "log");
  CHECK(log.find("calibration: round 1 of 3") != std::string::npos);
  CHECK(log.find("interrupted during the subject calibration") != std::string::npos);
  CHECK((!std::filesystem::exists(out) || std::filesystem::is_empty(out)));
}

TEST_CASE("the real bodytrack frame: automatic initialisation and a fit; the model's silhouettes overlap the masks") {
  const std::filesystem::path rel = "bodytrack-sequenceB/sequenceB_1";
  if (!test::have_data(rel / "CALIB" / "Camera1.cal")) return;
  const auto out = test::scratch_dir("run-bodytrack");
  // As the config runs for a user (the subject calibrated first), with one calibration round of
  // the default three, for time: the rounds repeat the same track-then-fit.
  REQUIRE(run(fmt::format("--config {} --dataset {} --set body.calibration_rounds=1 --out {}",
                          (test::config_dir() / "bodytrack" / "fit.toml").string(), (test::data_dir() / rel).string(),
                          out.string()),
              Calibration::as_default) == 0);
  const std::string m = slurp(out / "metrics.json");
  const double iou = json_number(m, "mean_silhouette_iou");
  MESSAGE("bodytrack sequenceB_1, HS-APF fit: mean silhouette IoU " << iou);
  CHECK(iou >= 0.6);
  // The calibration fitted the shapes to the real masks: the model explains them better after.
  const auto j = nlohmann::json::parse(m);
  REQUIRE(j.contains("calibration"));
  CHECK(j["calibration"]["rounds"] == 1);
  CHECK(j["calibration"]["iou_after"].get<double>() > j["calibration"]["iou_before"].get<double>() + 0.03);
  CHECK(!cv::imread((out / "overlays" / "00000_CAM3.png").string()).empty());
}

TEST_CASE("carving with tolerance: [carve] init_tolerance centres the initialisation on frame 0 carved strictly") {
  // The fixture's walk without its ground-truth angles (so mocap-run initialises itself), and in
  // three of the four cameras' masks a block bigger than the person, 1.9 m away: with
  // [carve] tolerance = 1 it carves (the fourth camera may disagree) and is the largest blob of
  // the hull, so the initialisation, which places the body on the largest blob, would start
  // there. Carved with tolerance 0 it is gone.
  const auto d = test::scratch_dir("run-strict-init");
  const auto cams = pipeline::room_rig();
  const Eigen::Vector3d lo(0.55, 0.55, 0.0), hi(1.25, 1.25, 1.7);
  for (std::size_t c = 0; c < cams.size(); ++c) {
    std::filesystem::create_directories(d / "masks" / cams[c].name);
    for (int f = 0; f < kFrames; ++f) {
      const auto name = std::filesystem::path("masks") / cams[c].name / fmt::format("{:04d}.png", f);
      cv::Mat m = cv::imread((dataset() / name).string(), cv::IMREAD_GRAYSCALE);
      REQUIRE(!m.empty());
      if (c < 3) {
        std::vector<cv::Point> corners;
        for (int k = 0; k < 8; ++k) {
          const Eigen::Vector3d p(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z());
          const Eigen::Vector2d px = cams[c].project(p);
          REQUIRE(px.allFinite());
          corners.emplace_back(int(std::lround(px.x())), int(std::lround(px.y())));
        }
        std::vector<cv::Point> hull;
        cv::convexHull(corners, hull);
        cv::fillConvexPoly(m, hull, cv::Scalar(255));
      }
      cv::imwrite((d / name).string(), m);
    }
  }
  std::filesystem::copy(dataset() / "calib", d / "calib");
  {
    std::string toml = slurp(dataset() / "dataset.toml");
    const auto at = toml.find("angles = ");
    REQUIRE(at != std::string::npos);
    toml.erase(at, toml.find('\n', at) + 1 - at);
    std::ofstream(d / "dataset.toml") << toml;
  }
  std::filesystem::copy(dataset() / "gt", d / "gt");
  const Eigen::VectorXd truth = pipeline::walking_motion(body(), 0);
  REQUIRE(run(fmt::format("--dataset {} --filter apf --frames 1 --set carve.tolerance=1 --set carve.init_tolerance=0 "
                          "--out {}",
                          d.string(), (d / "out").string())) == 0);
  const Eigen::VectorXd q = read_poses_csv(d / "out" / "poses.csv", body(), 1)[0];
  const double off = (q.head<2>() - truth.head<2>()).norm();
  MESSAGE("frame 0 initialised " << off << " m from the true root (the block is 1.9 m away)");
  CHECK(off < 0.15);
  // Centred on the tolerant hull instead (the default), the body starts on the block.
  REQUIRE(run(fmt::format("--dataset {} --filter apf --frames 1 --set carve.tolerance=1 --out {}", d.string(),
                          (d / "tolerant").string())) == 0);
  const Eigen::VectorXd qt = read_poses_csv(d / "tolerant" / "poses.csv", body(), 1)[0];
  MESSAGE("initialised on the tolerant hull: " << (qt.head<2>() - truth.head<2>()).norm() << " m from the true root");
  CHECK((qt.head<2>() - truth.head<2>()).norm() > 0.5);
}

TEST_CASE("mocap-bench likelihood measures each body against the reference, super-ellipsoids included") {
  const auto dir = test::scratch_dir("bench");
  const auto bodies = test::config_dir() / "body";
  // The bodytrack body comes from the real sequence's BodyShapeParameters.txt, when it is there.
  const bool bodytrack = test::have_data("bodytrack-sequenceB/sequenceB_1/BodyShapeParameters.txt");
  const std::string cmd = fmt::format(
      "{} likelihood --json --poses 64 --reference-poses 5 --seconds 0.05 --rounds 2 --body {} --body {} {} > {} 2> {}",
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
  CHECK(results.size() == (bodytrack ? 18u : 12u));  // bodies x 3 voxel sizes x 1 and 2 threads
  std::set<std::string> bodies_seen;
  std::set<double> sizes_seen;
  for (const auto& r : results) {
    bodies_seen.insert(r.at("body").get<std::string>());
    sizes_seen.insert(r.at("voxel_size_m").get<double>());
    CHECK(r.at("counts_match").get<bool>());
    for (const char* key : {"voxel_size_m", "threads", "evals_per_s", "reference_evals_per_s", "speedup_vs_reference"})
      CHECK(r.contains(key));
    CHECK(r.at("evals_per_s").get<double>() > 0);
    // The best of the rounds, in which the bodies took turns.
    CHECK(r.at("evals_per_s_worst_round").get<double>() <= r.at("evals_per_s").get<double>());
    CHECK(r.at("evals_per_s_worst_round").get<double>() > 0);
  }
  CHECK(parsed.at("rounds").get<int>() == 2);
  // Listed body by body, in the order given.
  CHECK(results.front().at("body") == "default");
  CHECK(results.back().at("body") == (bodytrack ? "bodytrack" : "superellipsoid"));
  CHECK(bodies_seen.count("default") == 1);
  CHECK(bodies_seen.count("superellipsoid") == 1);
  if (bodytrack) CHECK(bodies_seen.count("bodytrack") == 1);
  CHECK(sizes_seen == std::set<double>{0.01, 0.02, 0.04});  // 4 cm: coarse_to_fine's early layers
}

TEST_CASE("progress: plain lines when piped, a bar with ETA on a terminal") {
  const auto d = test::scratch_dir("run-progress");
  const std::string cmd = fmt::format("{} --dataset {} --filter spf{}", (test::bin_dir() / "mocap-run").string(),
                                      dataset().string(), kNoCalibration);
  // Piped (what a log file or CI gets): no carriage return, a line for the last frame.
  REQUIRE(std::system(fmt::format("{} --out {} 2>&1 | cat > {}", cmd, (d / "out").string(), (d / "piped.log").string())
                          .c_str()) == 0);
  const std::string piped = slurp(d / "piped.log");
  CHECK(piped.find('\r') == std::string::npos);
  CHECK(piped.find(fmt::format("frames   {0}/{0}", kFrames)) != std::string::npos);
  // In a pseudo-terminal (script(1)): the bar, redrawn in place, with the time left.
  if (std::system("command -v script > /dev/null 2>&1") != 0) {
    MESSAGE("script(1) not installed: the terminal half is skipped");
    return;
  }
  REQUIRE(std::system(fmt::format("script -qec '{} --out {}' /dev/null > {} 2>&1", cmd, (d / "out2").string(),
                                  (d / "tty.log").string())
                          .c_str()) == 0);
  const std::string tty = slurp(d / "tty.log");
  CHECK(tty.find('\r') != std::string::npos);
  CHECK(tty.find("[#") != std::string::npos);
  CHECK(tty.find("ETA") != std::string::npos);
  // One speed per run, named the same in the bar and the summary.
  CHECK(tty.find("frames/s") != std::string::npos);
  CHECK(tty.find("tracking,") == std::string::npos);
}

TEST_CASE("--set applies with --dataset --filter, and the banner shows what runs") {
  const auto d = test::scratch_dir("run-set");
  const std::string bin = (test::bin_dir() / "mocap-run").string();
  const std::string cmd =
      fmt::format("{} --dataset {} --filter spf --set filter.particles=37 --out {}{} > {} 2>&1", bin,
                  dataset().string(), (d / "out").string(), kNoCalibration, (d / "log").string());
  REQUIRE(std::system(cmd.c_str()) == 0);
  const std::string log = slurp(d / "log");
  CHECK(log.find("particles = 37") != std::string::npos);
  CHECK(log.find("beta = 20 (default)") != std::string::npos);
  // SPF evaluates each particle once a frame (and the limb search its 1 + 4 x 49): the override
  // reached the plugin.
  const auto m = nlohmann::json::parse(slurp(d / "out" / "metrics.json"));
  CHECK(m["evaluations_per_frame"].get<int>() == 37 + 197);
  // A misspelt key is refused, named, with no output.
  CHECK(std::system(fmt::format("{} --dataset {} --filter spf --set filter.partcles=37 --out {} > /dev/null 2> {}", bin,
                                dataset().string(), (d / "bad").string(), (d / "bad.log").string())
                        .c_str()) != 0);
  CHECK(slurp(d / "bad.log").find("filter.partcles") != std::string::npos);
  CHECK(!std::filesystem::exists(d / "bad"));
  // --filter without --dataset is refused rather than ignored.
  CHECK(std::system(fmt::format("{} --demo --filter spf > /dev/null 2> {}", bin, (d / "f.log").string()).c_str()) != 0);
  CHECK(slurp(d / "f.log").find("--filter goes with --dataset") != std::string::npos);
}

TEST_CASE("diagnostics: each camera's mask and the carved hull inside it; kept when the run fails") {
  const auto d = test::scratch_dir("run-diagnostics");
  const std::string bin = (test::bin_dir() / "mocap-run").string();
  REQUIRE(std::system(fmt::format("{} --dataset {} --filter spf --frames 6 --set output.diagnostics_every=5 --out {}{} "
                                  "> /dev/null 2>&1",
                                  bin, dataset().string(), (d / "out").string(), kNoCalibration)
                          .c_str()) == 0);
  for (const auto& cam : pipeline::room_rig()) {
    for (int f : {0, 5}) {
      const auto stem = d / "out" / "diagnostics" / fmt::format("{:05d}_{}", f, cam.name);
      const cv::Mat mask = cv::imread(stem.string() + "_mask.png", cv::IMREAD_GRAYSCALE);
      const cv::Mat hull = cv::imread(stem.string() + "_hull.png", cv::IMREAD_COLOR);
      REQUIRE(!mask.empty());
      REQUIRE(hull.size() == mask.size());
      // The hull's voxels (red) fall inside the silhouette that carved them.
      int red = 0, inside = 0;
      for (int v = 40; v < hull.rows; ++v)  // below the caption
        for (int u = 0; u < hull.cols; ++u)
          if (hull.at<cv::Vec3b>(v, u) == cv::Vec3b(40, 40, 230)) {
            ++red;
            inside += mask.at<unsigned char>(v, u) != 0;
          }
      CHECK(red > 200);
      CHECK(inside >= 0.9 * red);
    }
  }
  CHECK(!std::filesystem::exists(d / "out" / "diagnostics" / "00001_C1_mask.png"));
  // Nobody in view and no initial pose: initialisation fails, says what to try, and leaves
  // only the diagnostics.
  const auto empty = d / "empty";
  std::filesystem::create_directories(empty / "calib");
  std::ofstream toml(empty / "dataset.toml");
  toml << "name = \"empty\"\nfps = 25\nframes = 1\n[volume]\nmin = [-1.5, -1.5, 0]\nmax = [1.5, 1.5, 2]\nvoxel_size = "
          "0.05\n";
  for (const auto& c : pipeline::room_rig()) {
    write_opencv_camera(c, empty / "calib" / (c.name + ".yml"));
    std::filesystem::create_directories(empty / "masks" / c.name);
    cv::imwrite((empty / "masks" / c.name / "0000.png").string(), cv::Mat(c.height, c.width, CV_8U, cv::Scalar(0)));
    toml << "[[camera]]\nname = \"" << c.name << "\"\ncalibration = \"calib/" << c.name << ".yml\"\nmasks = \"masks/"
         << c.name << "/%04d.png\"\n";
  }
  toml.close();
  CHECK(std::system(fmt::format("{} --dataset {} --set output.diagnostics_every=1 --out {} > /dev/null 2> {}", bin,
                                empty.string(), (d / "failed").string(), (d / "failed.log").string())
                        .c_str()) == 256);
  const std::string why = slurp(d / "failed.log");
  CHECK(why.find("carves to nothing") != std::string::npos);
  CHECK(why.find("diagnostics_every") != std::string::npos);
  CHECK(std::filesystem::exists(d / "failed" / "diagnostics" / "00000_C1_hull.png"));
  CHECK(!std::filesystem::exists(d / "failed" / "poses.csv"));
  CHECK(!std::filesystem::exists(d / "failed" / "metrics.json"));
}

TEST_CASE("subject calibration: [body] calibrate fits the shapes first, writes the body, reports it") {
  const auto out = test::scratch_dir("run-calibrate");
  REQUIRE(run(fmt::format("--dataset {} --filter hsapf --out {} --threads 2 --set body.calibrate=true --set "
                          "body.calibration_frames=4 --set body.calibration_rounds=2 --frames 6",
                          dataset().string(), out.string()),
              Calibration::as_default) == 0);
  CHECK(slurp("run.log").find("calibration: round 2 of 2") != std::string::npos);
  const auto m = nlohmann::json::parse(slurp(out / "metrics.json"));
  REQUIRE(m.contains("calibration"));
  CHECK(m["calibration"]["frames"] == 4);
  CHECK(m["calibration"]["rounds"] == 2);
  CHECK(m["calibration"]["body"] == "calibration/body.toml");
  // (The fit's effect is tested against known subjects in test_likelihood and test_calibration;
  // this subject's bone lengths differ from the body's, which no shape can make up for.)
  CHECK(m["calibration"]["iou_before"].get<double>() > 0.5);
  CHECK(m["calibration"]["iou_after"].get<double>() > 0.5);
  CHECK(m["calibration"]["data"] == "silhouettes");
  CHECK(m["calibration"]["frames_used"].get<int>() >= 1);
  CHECK(m["frames"] == 6);  // the run itself tracks its frames, after the calibration
  // The fitted body is a body file like any other: same links and DoFs, other shapes.
  const BodyModel fitted = BodyModel::load(out / "calibration" / "body.toml");
  CHECK(fitted.name().ends_with("(calibrated)"));
  REQUIRE(fitted.link_count() == body().link_count());
  CHECK(fitted.dof_count() == body().dof_count());
  int changed = 0;
  for (int l = 0; l < body().link_count(); ++l)
    if (body().links()[std::size_t(l)].shape)
      changed += fitted.links()[std::size_t(l)].shape->semi_axes != body().links()[std::size_t(l)].shape->semi_axes;
  CHECK(changed > 0);
  const auto again = test::scratch_dir("run-calibrated-body");
  CHECK(run(fmt::format("--dataset {} --filter apf --out {} --frames 3 --set body.file='\"{}\"'", dataset().string(),
                        again.string(), (out / "calibration" / "body.toml").string())) == 0);
  CHECK(slurp(again / "metrics.json").find("\"calibration\"") == std::string::npos);
  // Without [body] file (the dataset's body, or the default one) a run calibrates unasked.
  const auto unasked = test::scratch_dir("run-calibrate-default");
  CHECK(run(fmt::format("--dataset {} --filter apf --out {} --frames 3 --set body.calibration_frames=2 --set "
                        "body.calibration_rounds=1",
                        dataset().string(), unasked.string()),
            Calibration::as_default) == 0);
  CHECK(slurp(unasked / "metrics.json").find("\"calibration\"") != std::string::npos);
  CHECK(std::filesystem::exists(unasked / "calibration" / "body.toml"));
  // A bad value is refused before anything runs, naming the key.
  CHECK(
      run(fmt::format("--dataset {} --filter hsapf --out {} --set body.calibrate=true --set body.calibration_frames=0",
                      dataset().string(), (out / "bad").string()),
          Calibration::as_default) == 1);
  CHECK(slurp("run.log").find("calibration_frames") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(out / "bad"));
  CHECK(run(fmt::format("--dataset {} --filter hsapf --out {} --set body.calibrate=true --set "
                        "'body.calibration_links=[\"torso\", \"tail\"]'",
                        dataset().string(), (out / "bad").string()),
            Calibration::as_default) == 1);
  CHECK(slurp("run.log").find("no link 'tail'") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(out / "bad"));
  // The hull instead of the masks.
  const auto vox = test::scratch_dir("run-calibrate-voxels");
  REQUIRE(run(fmt::format("--dataset {} --filter apf --out {} --frames 4 --set body.calibrate=true --set "
                          "body.calibration_frames=4 --set body.calibration_rounds=1 --set "
                          "body.calibration_data='\"voxels\"'",
                          dataset().string(), vox.string()),
              Calibration::as_default) == 0);
  CHECK(nlohmann::json::parse(slurp(vox / "metrics.json"))["calibration"]["data"] == "voxels");
}

TEST_CASE("[filter] budget sets every tracker's evaluations per frame") {
  for (const char* f : {"spf", "apf", "hsapf"}) {
    const auto out = test::scratch_dir(std::string("run-budget-") + f);
    REQUIRE(run(fmt::format("--dataset {} --filter {} --out {} --frames 2 --set filter.budget=600", dataset().string(),
                            f, out.string())) == 0);
    // The budget is the filter's; the limb search's 1 + 4 x 49 evaluations come on top.
    CHECK(json_number(slurp(out / "metrics.json"), "evaluations_per_frame") == 600 + 197);
    if (std::string(f) != "hsapf") continue;  // the search off, once
    const auto off = test::scratch_dir(std::string("run-budget-off-") + f);
    REQUIRE(run(fmt::format("--dataset {} --filter {} --out {} --frames 2 --set filter.budget=600 --set "
                            "filter.limb_search=0",
                            dataset().string(), f, off.string())) == 0);
    CHECK(json_number(slurp(off / "metrics.json"), "evaluations_per_frame") == 600);
  }
  CHECK(run(fmt::format("--dataset {} --filter apf --set filter.budget=0", dataset().string())) == 1);
  CHECK(slurp("run.log").find("budget") != std::string::npos);
}

TEST_CASE("[likelihood] coarse_to_fine: the same evaluations, tracked as well, on a grid coarsened once a frame") {
  // The rendered walk, HS-APF and APF, 8 frames, with and without; a bad value is refused.
  for (const char* f : {"apf", "hsapf"}) {
    double error[2] = {0, 0};
    for (int c2f = 0; c2f < 2; ++c2f) {
      const auto out = test::scratch_dir(fmt::format("run-c2f-{}-{}", f, c2f));
      REQUIRE(run(fmt::format("--dataset {} --filter {} --out {} --frames 8 --set likelihood.coarse_to_fine={}",
                              dataset().string(), f, out.string(), c2f ? "true" : "false")) == 0);
      const std::string m = slurp(out / "metrics.json");
      CHECK(json_number(m, "evaluations_per_frame") == 1000 + 197);  // with the limb search's
      error[c2f] = json_number(m, "mean_joint_error_mm");
    }
    MESSAGE(std::string(f) << ": mean joint error " << error[1] << " mm coarse-to-fine, " << error[0] << " mm without");
    CHECK(error[1] < 1.5 * error[0] + 10);
  }
  CHECK(run(fmt::format("--dataset {} --filter apf --frames 1 --set likelihood.coarse_to_fine=2",
                        dataset().string())) == 1);
  CHECK(slurp("run.log").find("coarse_to_fine") != std::string::npos);
}

TEST_CASE("[run] smoothing: poses_smoothed.csv is the fixed-lag Gaussian mean of the estimates, scored apart") {
  const auto out = test::scratch_dir("run-smoothing");
  REQUIRE(run(fmt::format("--dataset {} --filter apf --out {} --set run.smoothing=2", dataset().string(),
                          out.string())) == 0);
  const auto online = read_poses_csv(out / "poses.csv", body(), kFrames);
  const auto smooth = read_poses_csv(out / "poses_smoothed.csv", body(), kFrames);
  REQUIRE(smooth.size() == online.size());
  // The root's x by hand: weights exp(-k^2 / 2) for k = -2 .. 2 (sigma = lag / 2 = 1), cut at the ends.
  const int x = body().dof_index("root_tx");
  for (int t = 0; t < kFrames; ++t) {
    double sum = 0, wsum = 0;
    for (int k = std::max(0, t - 2); k <= std::min(kFrames - 1, t + 2); ++k) {
      const double w = std::exp(-0.5 * (k - t) * (k - t));
      sum += w * online[std::size_t(k)][x];
      wsum += w;
    }
    CHECK(smooth[std::size_t(t)][x] == doctest::Approx(sum / wsum).epsilon(1e-6));  // the CSV's rounding
  }
  const auto m = nlohmann::json::parse(slurp(out / "metrics.json"));
  REQUIRE(m.contains("smoothed"));
  CHECK(m["smoothed"]["lag"] == 2);
  CHECK(m["smoothed"]["mean_joint_error_mm"].get<double>() > 0);
  CHECK(m["smoothed"]["mean_angle_error_deg"].get<double>() > 0);
}

TEST_CASE("[refine] pose: the estimates fitted to the masks are closer to the truth, on any number of threads") {
  double error[2] = {0, 0};
  for (const bool refine : {false, true}) {
    const auto out = test::scratch_dir(refine ? "run-refine" : "run-refine-off");
    REQUIRE(
        run(fmt::format("--dataset {} --filter apf --out {} --threads 2 --set refine.pose={} --set refine.feedback={}",
                        dataset().string(), out.string(), refine, refine)) == 0);
    const auto m = nlohmann::json::parse(slurp(out / "metrics.json"));
    error[refine] = m["mean_joint_error_mm"].get<double>();
    CHECK(m.contains("pose_refine") == refine);
    if (!refine) continue;
    const auto& r = m["pose_refine"];
    CHECK(r["feedback"] == true);
    CHECK(r["mean_iou_after"].get<double>() > r["mean_iou_before"].get<double>());
    CHECK(r["moves_per_frame"].get<double>() > 0);
    CHECK(r["seconds"].get<double>() > 0);
    // The refinement runs its cameras in parallel: one thread gives the same poses.
    const auto one = test::scratch_dir("run-refine-1");
    REQUIRE(run(fmt::format("--dataset {} --filter apf --out {} --threads 1 --set refine.pose=true --set "
                            "refine.feedback=true",
                            dataset().string(), one.string())) == 0);
    CHECK(slurp(one / "poses.csv") == slurp(out / "poses.csv"));
  }
  MESSAGE("mean joint error " << error[0] << " mm, refined " << error[1] << " mm");
  CHECK(error[1] < error[0]);
}
