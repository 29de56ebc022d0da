// Cameras that give videos: the real Pose2Sim clips (H.264 and VP9) through VideoReader, a
// rendered dataset whose images are encoded losslessly by FFmpeg (FFV1) tracking exactly as the
// image files do, footage without background plates, and what bad videos get.
#include "mocap/dataset.h"
#include "mocap/error.h"
#include "mocap/log.h"
#include "mocap/pipeline/synth.h"
#include "mocap/pipeline/video.h"
#include "support/test_paths.h"
#include "tools/run_fixture.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <fstream>

using namespace mocap;
using namespace mocap::test_run;

namespace {

class QuietLogger final : public Logger {
 public:
  void write(LogLevel level, std::string_view m) override {
    if (level == LogLevel::Warn) warnings.emplace_back(m);
  }
  std::vector<std::string> warnings;
};

// Every image of the pattern `pattern` (frames 0..n-1), encoded by FFmpeg's lossless FFV1.
void encode(const std::filesystem::path& dir, const std::string& pattern, int n, double fps,
            const std::filesystem::path& video) {
  cv::VideoWriter w;
  for (int f = 0; f < n; ++f) {
    const cv::Mat grey =
        cv::imread((dir / fmt::format(fmt::runtime(fmt::format("{}", pattern)), f)).string(), cv::IMREAD_GRAYSCALE);
    REQUIRE(!grey.empty());
    if (!w.isOpened())
      REQUIRE(
          w.open(video.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), fps, grey.size(), true));
    cv::Mat bgr;
    cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
    w.write(bgr);
  }
}

// The demo walk rendered into `out` (images, masks, `plates` background frames), read back with
// its masks dropped: the run segments its images.
Dataset demo_images(const std::filesystem::path& out, int frames, int plates) {
  pipeline::SynthOptions o;
  o.demo = true;
  o.frames = frames;
  o.out = out;
  o.background_frames = plates;
  pipeline::make_dataset(o);
  Dataset ds = Dataset::load(out);
  for (auto& c : ds.cameras) c.masks.reset();
  ds.save(out);
  return ds;
}

std::string printf_pattern_to_fmt(std::string p) {
  const auto at = p.find("%04d");
  REQUIRE(at != std::string::npos);
  return p.replace(at, 4, "{:04d}");
}

}  // namespace

TEST_CASE("the real Pose2Sim videos: H.264 and VP9 decode, 100 frames at 60 fps, forward and back alike") {
  if (!test::have_data("mocap/pose2sim/cam02.mp4")) return;
  const auto dir = test::data_dir() / "mocap/pose2sim";
  const int widths[] = {1080, 1080, 1088, 1088};
  for (int k = 1; k <= 4; ++k) {
    pipeline::VideoReader v(dir / fmt::format("cam0{}.mp4", k));  // cam02 is VP9, the others H.264
    CHECK(v.width() == widths[k - 1]);
    CHECK(v.height() == 1920);
    CHECK(v.fps() == doctest::Approx(60));
    CHECK(v.frames() == 100);
    const cv::Mat late = v.read(60), early = v.read(10), last = v.read(99);
    CHECK(late.type() == CV_8UC1);
    CHECK(cv::norm(late, early, cv::NORM_L1) > 0);  // she moves
    pipeline::VideoReader fresh(dir / fmt::format("cam0{}.mp4", k));
    CHECK(cv::norm(fresh.read(10), early, cv::NORM_INF) == 0);  // going back reopens: the same frame
    CHECK(cv::norm(fresh.read(99), last, cv::NORM_INF) == 0);
    CHECK_THROWS_WITH_AS(fresh.read(100), doctest::Contains("frame 100 asked for, the video has 100"), Error);
  }
}

TEST_CASE("a dataset of FFV1 videos tracks exactly as its image files; frame_offset shifts it") {
  const auto d = test::scratch_dir("video-ffv1");
  const Dataset ds = demo_images(d / "images", 4, 5);  // segmented from the images, against the plates
  // The same images as one video per camera, two frames of something else in front.
  Dataset vs = ds;
  for (std::size_t k = 0; k < vs.cameras.size(); ++k) {
    auto& c = vs.cameras[k];
    const std::string pattern = printf_pattern_to_fmt(*c.images);
    const auto lead = d / "lead" / c.camera.name;
    std::filesystem::create_directories(lead);
    for (int f = 0; f < 6; ++f) {
      const auto from = d / "images" / fmt::format(fmt::runtime(pattern), std::max(f - 2, 0));
      const cv::Mat img = cv::imread(from.string(), cv::IMREAD_GRAYSCALE);
      cv::imwrite((lead / fmt::format("{:04d}.png", f)).string(), f < 2 ? cv::Mat(255 - img) : img);
    }
    c.video = d / "images" / (c.camera.name + ".mkv");
    encode(lead, "{:04d}.png", 6, ds.fps, *c.video);
    c.frame_offset = 2;
    c.images.reset();
  }
  vs.save(d / "images", "the same cameras, from videos");  // (in place: the plates and calibrations stay)
  REQUIRE(slurp(d / "images" / "dataset.toml").find("frame_offset = 2") != std::string::npos);
  REQUIRE(run(fmt::format("--dataset {} --filter apf --seed 2 --out {}", (d / "images").string(),
                          (d / "from-videos").string())) == 0);
  ds.save(d / "images");
  REQUIRE(run(fmt::format("--dataset {} --filter apf --seed 2 --out {}", (d / "images").string(),
                          (d / "from-images").string())) == 0);
  CHECK(slurp(d / "from-videos" / "poses.csv") == slurp(d / "from-images" / "poses.csv"));
  const std::string m = slurp(d / "from-videos" / "metrics.json");
  CHECK(json_number(m, "frames") == 4);
  CHECK(m.find("\"decode\"") != std::string::npos);
}

TEST_CASE("footage without background plates: the background is the clip's median") {
  const auto d = test::scratch_dir("video-median");
  demo_images(d / "ds", 30, 0);  // 1.2 s of the walk: she moves on, the room stays
  REQUIRE(run(fmt::format("--dataset {} --filter apf --seed 2 --frames 4 --set segmentation.refine=0 --out {}",
                          (d / "ds").string(), (d / "out").string())) == 0);
  CHECK(slurp("run.log").find("background from the median of 30 frames") != std::string::npos);
  const std::string m = slurp(d / "out" / "metrics.json");
  const double plain = json_number(m, "mean_silhouette_iou");
  MESSAGE("median background: silhouette IoU " << plain);
  CHECK(plain > 0.5);
  CHECK(m.find("clip_backgrounds") == std::string::npos);
  // [segmentation] refine (the default): the whole clip tracked once, each camera's background
  // estimated again with the tracked person left out, written and reported; the masks are at
  // least as good. The rendered room is known, so the background is checked against it.
  REQUIRE(run(fmt::format("--dataset {} --filter apf --seed 2 --frames 4 --out {}", (d / "ds").string(),
                          (d / "refined").string())) == 0);
  const std::string log = slurp("run.log");
  CHECK(log.find("refining the clip backgrounds, pass 1 of 1: tracking frames 0-29") != std::string::npos);
  const auto r = nlohmann::json::parse(slurp(d / "refined" / "metrics.json"));
  REQUIRE(r.contains("clip_backgrounds"));
  CHECK(r["clip_backgrounds"]["passes"] == 1);
  CHECK(r["frames"] == 4);
  const double refined = r["mean_silhouette_iou"].get<double>();
  MESSAGE("refined background: silhouette IoU " << refined);
  CHECK(refined > plain - 0.02);
  // Per frame with an overlay (every 25th: frame 0 of these 4), the mean over the cameras.
  const auto& per_frame = r.at("frame_silhouette_iou");
  CHECK(per_frame.at("frame") == nlohmann::json::array({0}));
  CHECK(per_frame.at("model")[0].get<double>() == doctest::Approx(refined).epsilon(1e-3));
  CHECK(per_frame.at("hull")[0].get<double>() == doctest::Approx(r["mean_hull_iou"].get<double>()).epsilon(1e-3));
  const Dataset ds = Dataset::load(d / "ds");
  const pipeline::SubjectRenderer room(ds.camera_models(), {});
  for (std::size_t k = 0; k < ds.cameras.size(); ++k) {
    const cv::Mat bg =
        cv::imread((d / "refined" / "segmentation" / (ds.cameras[k].camera.name + "_background.png")).string(),
                   cv::IMREAD_GRAYSCALE);
    REQUIRE(bg.size() == room.background(int(k)).size());
    cv::Mat diff;
    cv::absdiff(bg, room.background(int(k)), diff);
    // Sensor noise and the person's shadow-free shading aside, the room.
    CHECK(cv::mean(diff)[0] < 4.0);
  }
}

TEST_CASE("bad videos: a clear message naming the file; a size a codec pads is a warning") {
  const auto d = test::scratch_dir("video-bad");
  Dataset ds = demo_images(d / "ds", 3, 0);
  auto& c = ds.cameras[0];
  const std::string pattern = printf_pattern_to_fmt(*c.images);
  c.video = d / "ds" / "c1.mkv";
  encode(d / "ds", pattern, 3, ds.fps, *c.video);
  c.images.reset();
  QuietLogger log;
  {
    Dataset short_clip = ds;
    short_clip.frames = 3;
    short_clip.cameras[0].frame_offset = 1;
    CHECK_THROWS_WITH_AS(pipeline::check_dataset_videos(short_clip, log), doctest::Contains("needs frames 1 to 3 of"),
                         Error);
  }
  {
    Dataset rate = ds;
    rate.fps = 30;
    CHECK_THROWS_WITH_AS(pipeline::check_dataset_videos(rate, log),
                         doctest::Contains("runs at 25 fps but the dataset at 30"), Error);
  }
  {
    Dataset padded = ds;
    padded.cameras[0].camera.width += 8;  // as the 1088-wide calibration of a 1080-wide video
    pipeline::check_dataset_videos(padded, log);
    CHECK(padded.cameras[0].camera.width == ds.cameras[0].camera.width);
    REQUIRE(log.warnings.size() == 1);
    CHECK(log.warnings[0].find("taken as the calibrated image's top-left") != std::string::npos);
    Dataset scaled = ds;
    scaled.cameras[0].camera.width *= 2;
    CHECK_THROWS_WITH_AS(pipeline::check_dataset_videos(scaled, log), doctest::Contains("calibration is 1280x480"),
                         Error);
  }
  // A truncated file, and a file that is no video.
  const std::string bytes = slurp(*c.video);
  std::ofstream(d / "cut.mkv", std::ios::binary) << bytes.substr(0, 300);
  CHECK_THROWS_WITH_AS(pipeline::VideoReader(d / "cut.mkv"), doctest::Contains("cut.mkv"), Error);
  std::ofstream(d / "text.mp4") << "not a video\n";
  CHECK_THROWS_WITH_AS(pipeline::VideoReader(d / "text.mp4"), doctest::Contains("text.mp4: cannot"), Error);
  CHECK_THROWS_WITH_AS(pipeline::VideoReader(d / "none.mp4"), doctest::Contains("none.mp4: video not found"), Error);
  // Images and a video for one camera: refused by the dataset reader, naming the key.
  ds.cameras[0].images = "images/C1/%04d.png";
  ds.save(d / "ds");
  CHECK_THROWS_WITH_AS(Dataset::load(d / "ds"), doctest::Contains("images or a video, not both"), Error);
}
