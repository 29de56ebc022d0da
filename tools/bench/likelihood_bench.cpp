// mocap-bench likelihood: evaluations per second of the span rasterizer and of the plain
// reference in the same run, for voxel sizes 4, 2 and 1 cm on 1 and 2 threads (4 cm is the coarse grid of
// [likelihood] coarse_to_fine's early layers), for each body:
// the default ellipsoids, the shipped super-ellipsoid body and the bodytrack body, so that the
// paper's model is measured beside the easy case.
#include "bench/likelihood_bench.h"

#include "mocap/pipeline/scene.h"
#include "mocap/pipeline/tool_main.h"
#include "mocap/bodytrack.h"
#include "mocap/dataset.h"
#include "mocap/evaluator.h"
#include "mocap/likelihood/overlap_likelihood.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tbb/info.h>

#include <chrono>
#include <cstdio>
#include <vector>

namespace mocap::bench {

namespace {

using Clock = std::chrono::steady_clock;

// Reference scoring through the same evaluator, so both sides get the same threads.
class ReferenceLikelihood final : public Likelihood {
 public:
  explicit ReferenceLikelihood(const likelihood::OverlapLikelihood& fast) : fast_(fast) {}
  std::unique_ptr<LikelihoodScratch> make_scratch() const override { return std::make_unique<LikelihoodScratch>(); }
  double log_weight(const double* q, int level, LikelihoodScratch&) const override {
    return likelihood::OverlapLikelihood::eq8_log_weight(fast_.reference_counts(q, level));
  }

 private:
  const likelihood::OverlapLikelihood& fast_;
};

struct Rate {
  double evals_per_s;
  double seconds;
  std::int64_t evals;
};

Rate measure(ParticleEvaluator& ev, const Eigen::MatrixXd& poses, double min_seconds) {
  Eigen::VectorXd w;
  ev.evaluate(poses, -1, w);  // warm-up: scratch, caches
  std::int64_t n = 0;
  const auto t0 = Clock::now();
  double dt = 0;
  do {
    ev.evaluate(poses, -1, w);
    n += poses.cols();
    dt = std::chrono::duration<double>(Clock::now() - t0).count();
  } while (dt < min_seconds);
  return {double(n) / dt, dt, n};
}

struct Result {
  std::string body;
  int parts;
  double voxel_size;
  int threads;
  double evals_per_s, reference_evals_per_s, ns_per_voxel, mean_body_voxels;
  bool counts_match;
  std::int64_t checked;
};

}  // namespace

void bench_body(const std::string& name, const BodyModel& body, const LikelihoodBenchOptions& o,
                std::vector<Result>& results) {
  const Eigen::VectorXd truth = pipeline::walking_pose(body);
  const Eigen::MatrixXd poses = pipeline::perturbed_poses(body, truth, o.poses, 7);
  const Eigen::MatrixXd ref_poses = poses.leftCols(std::min<Eigen::Index>(o.reference_poses, poses.cols()));
  int parts = 0;
  for (const auto& l : body.links()) parts += l.shape.has_value();
  const int max_threads = std::min(2, tbb::info::default_concurrency());
  for (const double vs : {0.04, 0.02, 0.01}) {
    const VoxelGrid Z = pipeline::person_grid(body, truth, vs, 2024);
    likelihood::OverlapLikelihood fast(body, body.shbm());
    fast.set_grid(&Z);
    ReferenceLikelihood ref(fast);
    // Counts of every reference pose against the fast path.
    auto scratch = fast.make_scratch();
    bool match = true;
    for (Eigen::Index j = 0; j < ref_poses.cols(); ++j)
      match = match &&
              fast.counts(ref_poses.col(j).data(), -1, *scratch) == fast.reference_counts(ref_poses.col(j).data(), -1);
    double body_voxels = 0;
    for (Eigen::Index j = 0; j < poses.cols(); ++j)
      body_voxels += double(fast.counts(poses.col(j).data(), -1, *scratch).body);
    body_voxels /= double(poses.cols());
    for (int threads = 1; threads <= max_threads; ++threads) {
      if (!o.json)
        std::fprintf(stderr, "likelihood: %s body, %.0f cm voxels, %d thread%s ...\n", name.c_str(), vs * 100, threads,
                     threads > 1 ? "s" : "");
      ParticleEvaluator ev(threads);
      ev.set_likelihood(&fast);
      const Rate f = measure(ev, poses, o.seconds);
      ParticleEvaluator rev(threads);
      rev.set_likelihood(&ref);
      const Rate r = measure(rev, ref_poses, o.seconds);
      results.push_back({name, parts, vs, threads, f.evals_per_s, r.evals_per_s,
                         1e9 / f.evals_per_s / body_voxels * threads, body_voxels, match, ref_poses.cols()});
    }
  }
}

int run_likelihood_bench(const LikelihoodBenchOptions& o) {
  std::vector<Result> results;
  for (const auto& file : o.body_files)
    bench_body(std::filesystem::path(file).stem().string(), BodyModel::load(file), o, results);
  if (!o.bodytrack_dir.empty()) {
    const auto shape = std::filesystem::path(o.bodytrack_dir) / "BodyShapeParameters.txt";
    const BodyModel base = BodyModel::load(pipeline::config_dir() / "body" / "default.toml");
    bench_body("bodytrack", bodytrack_body(shape, base), o, results);
  }
  // Each body's rate beside the first body's at the same voxel size and threads.
  auto first_rate = [&](const Result& r) {
    for (const auto& f : results)
      if (f.body == results.front().body && f.voxel_size == r.voxel_size && f.threads == r.threads)
        return f.evals_per_s;
    return r.evals_per_s;
  };
  if (o.json) {
    nlohmann::ordered_json items = nlohmann::ordered_json::array();
    auto fixed = [](double v, int decimals) { return std::stod(fmt::format("{:.{}f}", v, decimals)); };
    for (const auto& r : results)
      items.push_back({{"body", r.body},
                       {"parts", r.parts},
                       {"voxel_size_m", r.voxel_size},
                       {"threads", r.threads},
                       {"evals_per_s", fixed(r.evals_per_s, 1)},
                       {"reference_evals_per_s", fixed(r.reference_evals_per_s, 2)},
                       {"speedup_vs_reference", fixed(r.evals_per_s / r.reference_evals_per_s, 1)},
                       {fmt::format("vs_{}_body", results.front().body), fixed(r.evals_per_s / first_rate(r), 3)},
                       {"ns_per_covered_voxel", fixed(r.ns_per_voxel, 3)},
                       {"mean_covered_voxels", fixed(r.mean_body_voxels, 1)},
                       {"counts_match", r.counts_match},
                       {"poses_checked", r.checked}});
    const nlohmann::ordered_json j = {{"benchmark", "likelihood"},
                                      {"poses", o.poses},
                                      {"reference_poses", o.reference_poses},
                                      {"volume_m", {3, 3, 2}},
                                      {"results", items}};
    fmt::print("{}\n", j.dump());
  } else {
    fmt::print(
        "likelihood benchmark: {} poses ({} for the reference), volume 3 x 3 x 2 m; 'vs first': rate over the {} "
        "body's\n",
        o.poses, o.reference_poses, results.front().body);
    fmt::print("{:>15} {:>7} {:>7} {:>12} {:>12} {:>9} {:>9} {:>9} {:>10} {:>7}\n", "body", "voxel", "threads",
               "evals/s", "reference/s", "speedup", "vs first", "ns/voxel", "|D| mean", "counts");
    for (const auto& r : results)
      fmt::print("{:>15} {:>5.0f}cm {:>7} {:>12.0f} {:>12.1f} {:>8.0f}x {:>8.2f}x {:>9.3f} {:>10.0f} {:>7}\n", r.body,
                 r.voxel_size * 100, r.threads, r.evals_per_s, r.reference_evals_per_s,
                 r.evals_per_s / r.reference_evals_per_s, r.evals_per_s / first_rate(r), r.ns_per_voxel,
                 r.mean_body_voxels, r.counts_match ? "same" : "DIFFER");
  }
  for (const auto& r : results)
    if (!r.counts_match) return 3;
  return 0;
}

}  // namespace mocap::bench
