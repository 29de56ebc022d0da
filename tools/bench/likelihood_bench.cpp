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

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <deque>
#include <memory>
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

Rate measure(ParticleEvaluator& ev, const Eigen::MatrixXd& poses, double min_seconds, bool warm_up) {
  Eigen::VectorXd w;
  if (warm_up) ev.evaluate(poses, -1, w);  // scratch, caches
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
  std::size_t order;  // the body's place in the order given
  std::string body;
  int parts;
  double voxel_size;
  int threads;
  double evals_per_s, reference_evals_per_s, ns_per_voxel, mean_body_voxels;
  double evals_per_s_worst;  // the slowest round's rate
  bool counts_match;
  std::int64_t checked;
};

// One body on one grid: its poses, the fast and the reference likelihood, and the checks.
struct Case {
  std::string name;
  int parts = 0;
  Eigen::MatrixXd poses, ref_poses;
  VoxelGrid Z;
  std::unique_ptr<likelihood::OverlapLikelihood> fast;
  std::unique_ptr<ReferenceLikelihood> ref;
  bool match = true;
  double body_voxels = 0;
};

std::unique_ptr<Case> make_case(const std::string& name, const BodyModel& body, double vs,
                                const LikelihoodBenchOptions& o) {
  auto c = std::make_unique<Case>();
  c->name = name;
  for (const auto& l : body.links()) c->parts += l.shape.has_value();
  const Eigen::VectorXd truth = pipeline::walking_pose(body);
  c->poses = pipeline::perturbed_poses(body, truth, o.poses, 7);
  c->ref_poses = c->poses.leftCols(std::min<Eigen::Index>(o.reference_poses, c->poses.cols()));
  c->Z = pipeline::person_grid(body, truth, vs, 2024);
  c->fast = std::make_unique<likelihood::OverlapLikelihood>(body, body.shbm());
  c->fast->set_grid(&c->Z);
  c->ref = std::make_unique<ReferenceLikelihood>(*c->fast);
  // Counts of every reference pose against the fast path.
  auto scratch = c->fast->make_scratch();
  for (Eigen::Index j = 0; j < c->ref_poses.cols(); ++j)
    c->match = c->match && c->fast->counts(c->ref_poses.col(j).data(), -1, *scratch) ==
                               c->fast->reference_counts(c->ref_poses.col(j).data(), -1);
  for (Eigen::Index j = 0; j < c->poses.cols(); ++j)
    c->body_voxels += double(c->fast->counts(c->poses.col(j).data(), -1, *scratch).body);
  c->body_voxels /= double(c->poses.cols());
  return c;
}

}  // namespace

int run_likelihood_bench(const LikelihoodBenchOptions& o) {
  std::deque<std::pair<std::string, BodyModel>> bodies;  // stable addresses: the likelihoods keep them
  for (const auto& file : o.body_files)
    bodies.emplace_back(std::filesystem::path(file).stem().string(), BodyModel::load(file));
  if (!o.bodytrack_dir.empty()) {
    const auto shape = std::filesystem::path(o.bodytrack_dir) / "BodyShapeParameters.txt";
    const BodyModel base = BodyModel::load(pipeline::config_dir() / "body" / "default.toml");
    bodies.emplace_back("bodytrack", bodytrack_body(shape, base));
  }
  // For each voxel size and thread count, the bodies take turns in every round, and each
  // body's rate is its best round: the machine's speed may drift between measurements, and
  // turns keep the bodies' ratios (vs_<first>_body) from following the drift.
  const int max_threads = std::min(2, tbb::info::default_concurrency());
  const double per_round = o.seconds / o.rounds;
  std::vector<Result> results;
  for (const double vs : {0.04, 0.02, 0.01}) {
    std::vector<std::unique_ptr<Case>> cases;
    for (const auto& [name, body] : bodies) cases.push_back(make_case(name, body, vs, o));
    for (int threads = 1; threads <= max_threads; ++threads) {
      std::vector<std::unique_ptr<ParticleEvaluator>> fast_ev, ref_ev;
      for (const auto& c : cases) {
        fast_ev.push_back(std::make_unique<ParticleEvaluator>(threads));
        fast_ev.back()->set_likelihood(c->fast.get());
        ref_ev.push_back(std::make_unique<ParticleEvaluator>(threads));
        ref_ev.back()->set_likelihood(c->ref.get());
      }
      std::vector<double> best(cases.size(), 0.0), worst(cases.size(), 1e300), ref_best(cases.size(), 0.0);
      for (int round = 0; round < o.rounds; ++round) {
        if (!o.json)
          std::fprintf(stderr, "likelihood: %.0f cm voxels, %d thread%s, round %d of %d ...\n", vs * 100, threads,
                       threads > 1 ? "s" : "", round + 1, o.rounds);
        for (std::size_t b = 0; b < cases.size(); ++b) {
          const Rate f = measure(*fast_ev[b], cases[b]->poses, per_round, round == 0);
          const Rate r = measure(*ref_ev[b], cases[b]->ref_poses, per_round, round == 0);
          best[b] = std::max(best[b], f.evals_per_s);
          worst[b] = std::min(worst[b], f.evals_per_s);
          ref_best[b] = std::max(ref_best[b], r.evals_per_s);
        }
      }
      for (std::size_t b = 0; b < cases.size(); ++b) {
        const Case& c = *cases[b];
        results.push_back({b, c.name, c.parts, vs, threads, best[b], ref_best[b],
                           1e9 / best[b] / c.body_voxels * threads, c.body_voxels, worst[b], c.match,
                           c.ref_poses.cols()});
      }
    }
  }
  // Listed body by body, as the bodies were given.
  std::stable_sort(results.begin(), results.end(), [](const Result& a, const Result& b) { return a.order < b.order; });
  // Each body's rate beside the first body's at the same voxel size and threads.
  auto first_rate = [&](const Result& r) {
    for (const auto& f : results)
      if (f.order == 0 && f.voxel_size == r.voxel_size && f.threads == r.threads) return f.evals_per_s;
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
                       {"evals_per_s_worst_round", fixed(r.evals_per_s_worst, 1)},
                       {"reference_evals_per_s", fixed(r.reference_evals_per_s, 2)},
                       {"speedup_vs_reference", fixed(r.evals_per_s / r.reference_evals_per_s, 1)},
                       {fmt::format("vs_{}_body", results.front().body), fixed(r.evals_per_s / first_rate(r), 3)},
                       {"ns_per_covered_voxel", fixed(r.ns_per_voxel, 3)},
                       {"mean_covered_voxels", fixed(r.mean_body_voxels, 1)},
                       {"counts_match", r.counts_match},
                       {"poses_checked", r.checked}});
    const nlohmann::ordered_json j = {
        {"benchmark", "likelihood"}, {"poses", o.poses},      {"reference_poses", o.reference_poses},
        {"rounds", o.rounds},        {"volume_m", {3, 3, 2}}, {"results", items}};
    fmt::print("{}\n", j.dump());
  } else {
    fmt::print(
        "likelihood benchmark: {} poses ({} for the reference), volume 3 x 3 x 2 m; best of {} rounds, the bodies "
        "taking turns; 'vs first': rate over the {} body's\n",
        o.poses, o.reference_poses, o.rounds, results.front().body);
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
