// mocap-bench carve: frames per second of the Embree carver and of the brute-force reference
// on a rendered frame (4 cameras, 640 x 480, a 3 x 3 x 2 m volume), 2 and 1 cm, 1 and 2 threads.
#include "bench/carve_bench.h"

#include "mocap/pipeline/scene.h"
#include "mocap/carve/carver.h"
#include "mocap/carve/reference.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tbb/info.h>

#include <chrono>
#include <cstdio>

namespace mocap::bench {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Result {
  double voxel_size;
  int threads;
  double fps, reference_fps, agreement, setup_s;
  std::int64_t occupied, reference_occupied, columns_cast, columns;
};
}  // namespace

int run_carve_bench(const CarveBenchOptions& o) {
  const BodyModel body = BodyModel::load(o.body_file);
  const auto cams = pipeline::room_rig();
  if (!o.json) std::fprintf(stderr, "carve: rendering the frame ...\n");
  const std::vector<cv::Mat> masks =
      pipeline::render_masks(body.varied(2024, 0.10), pipeline::walking_pose(body, 0.1, -0.2), cams);
  std::vector<Result> results;
  const int max_threads = std::min(2, tbb::info::default_concurrency());
  for (const double vs : {0.02, 0.01}) {
    const VoxelGrid volume = VoxelGrid::covering({-1.5, -1.5, 0.0}, {1.5, 1.5, 2.0}, vs);
    for (int threads = 1; threads <= max_threads; ++threads) {
      if (!o.json)
        std::fprintf(stderr, "carve: %.0f cm voxels, %d thread%s ...\n", vs * 100, threads, threads > 1 ? "s" : "");
      carve::CarveOptions co;
      co.threads = threads;
      auto t0 = Clock::now();
      carve::SilhouetteCarver carver(cams, volume, {}, co);
      const double setup = since(t0);
      VoxelGrid fast;
      carve::CarveReport rep = carver.carve(masks, fast);  // warm-up
      int frames = 0;
      t0 = Clock::now();
      do {
        rep = carver.carve(masks, fast);
        ++frames;
      } while (since(t0) < o.seconds);
      const double fps = frames / since(t0);
      VoxelGrid ref = volume;
      int ref_frames = 0;
      t0 = Clock::now();
      do {
        carve::reference_carve(cams, masks, {}, co, ref);
        ++ref_frames;
      } while (since(t0) < std::min(o.seconds, 0.5));
      const double ref_fps = ref_frames / since(t0);
      std::int64_t equal = 0;
      for (std::size_t w = 0; w < ref.words().size(); ++w)
        equal += 64 - std::popcount(ref.words()[w] ^ fast.words()[w]);
      const std::int64_t padding = std::int64_t(ref.words().size()) * 64 - ref.voxel_count();
      results.push_back({vs, threads, fps, ref_fps, double(equal - padding) / double(ref.voxel_count()), setup,
                         fast.count(), ref.count(), rep.columns_cast, std::int64_t(volume.nx()) * volume.ny()});
    }
  }
  if (o.json) {
    auto fixed = [](double v, int decimals) { return std::stod(fmt::format("{:.{}f}", v, decimals)); };
    nlohmann::ordered_json items = nlohmann::ordered_json::array();
    for (const auto& r : results)
      items.push_back({{"voxel_size_m", r.voxel_size},
                       {"threads", r.threads},
                       {"fps", fixed(r.fps, 2)},
                       {"reference_fps", fixed(r.reference_fps, 3)},
                       {"speedup_vs_reference", fixed(r.fps / r.reference_fps, 1)},
                       {"agreement", fixed(r.agreement, 6)},
                       {"occupied", r.occupied},
                       {"reference_occupied", r.reference_occupied},
                       {"columns_cast", r.columns_cast},
                       {"columns", r.columns},
                       {"setup_s", fixed(r.setup_s, 3)}});
    const nlohmann::ordered_json j = {{"benchmark", "carve"},
                                      {"cameras", cams.size()},
                                      {"image", {640, 480}},
                                      {"volume_m", {3, 3, 2}},
                                      {"results", items}};
    fmt::print("{}\n", j.dump());
  } else {
    fmt::print("carve benchmark: {} cameras, 640 x 480, volume 3 x 3 x 2 m, a rendered person\n", cams.size());
    fmt::print("{:>7} {:>7} {:>10} {:>12} {:>9} {:>10} {:>10} {:>10} {:>8}\n", "voxel", "threads", "fps", "reference",
               "speedup", "agreement", "occupied", "reference", "setup s");
    for (const auto& r : results)
      fmt::print("{:>5.0f}cm {:>7} {:>10.1f} {:>12.3f} {:>8.0f}x {:>10.5f} {:>10} {:>10} {:>8.2f}\n",
                 r.voxel_size * 100, r.threads, r.fps, r.reference_fps, r.fps / r.reference_fps, r.agreement,
                 r.occupied, r.reference_occupied, r.setup_s);
  }
  return 0;
}

}  // namespace mocap::bench
