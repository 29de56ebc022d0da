#include "mocap/likelihood/shape_fit.h"

#include "mocap/error.h"
#include "mocap/likelihood/posed_shape.h"
#include "mocap/likelihood/span_rasterizer.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <memory>

namespace mocap::likelihood {

void ShapeFitOptions::validate() const {
  if (!(max_change > 0 && max_change < 0.9))
    throw Error(fmt::format("shape fit: max_change {} must lie in (0, 0.9)", max_change));
  if (!(margin >= 0 && margin <= 1)) throw Error(fmt::format("shape fit: margin {} must lie in [0, 1] m", margin));
  if (!(outside_cost > 0 && outside_cost <= 100))
    throw Error(fmt::format("shape fit: outside_cost {} must lie in (0, 100]", outside_cost));
  if (!(min_precision >= 0 && min_precision <= 1))
    throw Error(fmt::format("shape fit: min_precision {} must lie in [0, 1]", min_precision));
}

namespace {

// Foreground voxels of rows ix in [lo.x, hi.x], iy in [lo.y, hi.y], iz in [lo.z, hi.z].
std::int64_t foreground_in_box(const VoxelGrid& Z, const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) {
  std::int64_t n = 0;
  const int w0 = lo.z() >> 6, w1 = hi.z() >> 6;
  for (int iy = lo.y(); iy <= hi.y(); ++iy)
    for (int ix = lo.x(); ix <= hi.x(); ++ix) {
      const std::uint64_t* r = Z.row(ix, iy);
      for (int w = w0; w <= w1; ++w) {
        std::uint64_t m = ~std::uint64_t(0);
        if (w == w0) m &= ~std::uint64_t(0) << (lo.z() & 63);
        if (w == w1) m &= ~std::uint64_t(0) >> (63 - (hi.z() & 63));
        n += std::popcount(r[w] & m);
      }
    }
  return n;
}

}  // namespace

// The frames with what does not change while the shapes do: each link's world pose (the
// kinematics are fixed) and the foreground near the starting body.
class VoxelScorer final : public ShapeScorer {
 public:
  // The per-frame measure: the fit's score (outside_cost > 0) or the IoU (outside_cost = 0).
  VoxelScorer(const BodyModel& box_body, std::span<const Eigen::VectorXd> poses,
              std::span<const VoxelGrid* const> grids, double margin, double outside_cost)
      : outside_cost_(outside_cost) {
    if (poses.size() != grids.size())
      throw Error(fmt::format("shape fit: {} poses for {} grids", poses.size(), grids.size()));
    if (poses.empty()) throw Error("shape fit: no frames");
    for (int l = 0; l < box_body.link_count(); ++l)
      if (box_body.links()[std::size_t(l)].shape) links_.push_back(l);
    for (std::size_t f = 0; f < poses.size(); ++f) {
      const VoxelGrid& Z = *grids[f];
      box_body.check_pose(poses[f], "shape fit");
      Frame fr;
      fr.Z = &Z;
      fr.links = box_body.forward(poses[f]);
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
      for (const int l : links_) {
        const PosedShape s = posed(*box_body.links()[std::size_t(l)].shape, fr.links[std::size_t(l)]);
        lo = lo.cwiseMin(s.c - s.half_extent());
        hi = hi.cwiseMax(s.c + s.half_extent());
      }
      Eigen::Vector3i ilo, ihi;
      for (int a = 0; a < 3; ++a) {
        ilo[a] = std::max(0, int(std::floor((lo[a] - margin - Z.origin()[a]) / Z.voxel_size())));
        ihi[a] = std::min(Z.dims()[a] - 1, int(std::floor((hi[a] + margin - Z.origin()[a]) / Z.voxel_size())));
      }
      fr.foreground =
          ilo.x() <= ihi.x() && ilo.y() <= ihi.y() && ilo.z() <= ihi.z() ? foreground_in_box(Z, ilo, ihi) : 0;
      frames_.push_back(std::move(fr));
    }
  }

  const std::vector<int>& links() const { return links_; }

  std::size_t frames() const override { return frames_.size(); }

  /// The share of shaped link i's own voxels that are foreground in frame f, with `shape`.
  double part_precision(std::size_t i, std::size_t f, const std::vector<SuperEllipsoid>& shapes) override {
    const SuperEllipsoid& shape = shapes[i];
    const Frame& fr = frames_[f];
    const PosedShape one = posed(shape, fr.links[std::size_t(links_[i])]);
    ensure(*fr.Z);
    const OverlapCounts c = rasterizer_->count(*fr.Z, std::span<const PosedShape>(&one, 1));
    return c.body > 0 ? double(c.overlap) / double(c.body) : 0.0;
  }

  void per_frame(const std::vector<SuperEllipsoid>& shapes, const std::vector<std::size_t>& subset,
                 std::vector<double>& out) override {
    out.clear();
    const std::size_t n = subset.empty() ? frames_.size() : subset.size();
    for (std::size_t k = 0; k < n; ++k) {
      const Frame& fr = frames_[subset.empty() ? k : subset[k]];
      posed_.clear();
      for (std::size_t i = 0; i < links_.size(); ++i)
        posed_.push_back(posed(shapes[i], fr.links[std::size_t(links_[i])]));
      ensure(*fr.Z);
      const OverlapCounts c = rasterizer_->count(*fr.Z, posed_);
      const double fg = double(fr.foreground), in = double(c.overlap), out_of_hull = double(c.body - c.overlap);
      if (outside_cost_ > 0) out.push_back(fg > 0 ? (in - outside_cost_ * out_of_hull) / fg : 0.0);
      else out.push_back(fg + out_of_hull > 0 ? in / (fg + out_of_hull) : 0.0);
    }
  }
  void frame_iou(const std::vector<SuperEllipsoid>& shapes, std::vector<double>& out) override {
    const double keep = outside_cost_;
    outside_cost_ = 0;
    per_frame(shapes, {}, out);
    outside_cost_ = keep;
  }

 private:
  struct Frame {
    const VoxelGrid* Z = nullptr;
    std::vector<LinkPose> links;
    std::int64_t foreground = 0;
  };
  void ensure(const VoxelGrid& Z) {
    if (rasterizer_ && Z.words().size() == grid_words_) return;
    rasterizer_ = std::make_unique<SpanRasterizer>(Z);
    grid_words_ = Z.words().size();
  }
  double outside_cost_;
  std::vector<int> links_;
  std::vector<Frame> frames_;
  std::unique_ptr<SpanRasterizer> rasterizer_;
  std::size_t grid_words_ = 0;
  std::vector<PosedShape> posed_;
};

namespace {

// One coordinate of a part's shape: which quantity a step changes.
enum class Move { Girth, X, Y, Top, Bottom, E1, E2 };

// `s` moved by the relative step d (centre: d times the starting long semi-axis), or false
// where that leaves [start (1 - m), start (1 + m)] (exponents also (0, 2]).
bool apply(Move mv, double d, const SuperEllipsoid& start, double m, SuperEllipsoid& s) {
  auto within = [&](double v, double v0) { return v >= v0 * (1 - m) - 1e-12 && v <= v0 * (1 + m) + 1e-12; };
  switch (mv) {
    case Move::Girth:
      s.semi_axes.x() *= 1 + d;
      s.semi_axes.y() *= 1 + d;
      return within(s.semi_axes.x(), start.semi_axes.x()) && within(s.semi_axes.y(), start.semi_axes.y());
    case Move::X:
      s.semi_axes.x() *= 1 + d;
      return within(s.semi_axes.x(), start.semi_axes.x());
    case Move::Y:
      s.semi_axes.y() *= 1 + d;
      return within(s.semi_axes.y(), start.semi_axes.y());
    case Move::Top:
    case Move::Bottom: {
      // One end along the link's z axis moves by d a_z (start), the other stays.
      const double h = 0.5 * d * start.semi_axes.z();
      s.semi_axes.z() += h;
      s.centre.z() += mv == Move::Top ? h : -h;
      return within(s.semi_axes.z(), start.semi_axes.z()) &&
             std::abs(s.centre.z() - start.centre.z()) <= m * start.semi_axes.z() + 1e-12;
    }
    case Move::E1:
      s.e1 *= 1 + d;
      return s.e1 <= 2.0 && within(s.e1, start.e1);
    case Move::E2:
      s.e2 *= 1 + d;
      return s.e2 <= 2.0 && within(s.e2, start.e2);
  }
  return false;
}

}  // namespace

double mean_voxel_iou(const BodyModel& body, const BodyModel& box_body, std::span<const Eigen::VectorXd> poses,
                      std::span<const VoxelGrid* const> grids, double margin) {
  VoxelScorer score(box_body, poses, grids, margin, 0.0);
  std::vector<SuperEllipsoid> shapes;
  for (const int l : score.links()) {
    if (l >= body.link_count() || !body.links()[std::size_t(l)].shape)
      throw Error(fmt::format("shape fit: body '{}' has no shape on link {}", body.name(), l));
    shapes.push_back(*body.links()[std::size_t(l)].shape);
  }
  return score.iou(shapes);
}

double ShapeScorer::iou(const std::vector<SuperEllipsoid>& shapes) {
  std::vector<double> v;
  frame_iou(shapes, v);
  double sum = 0;
  for (const double x : v) sum += x;
  return v.empty() ? 0.0 : sum / double(v.size());
}

double ShapeScorer::mean(const std::vector<SuperEllipsoid>& shapes) {
  std::vector<double> v;
  per_frame(shapes, {}, v);
  double sum = 0;
  for (const double x : v) sum += x;
  return v.empty() ? 0.0 : sum / double(v.size());
}

BodyModel fit_shapes(const BodyModel& body, std::span<const Eigen::VectorXd> poses,
                     std::span<const VoxelGrid* const> grids, const ShapeFitOptions& o, ShapeFitReport* report,
                     const BodyModel* bounds_from) {
  o.validate();
  VoxelScorer score(body, poses, grids, o.margin, o.outside_cost);
  return fit_shapes(body, score, o, report, bounds_from);
}

BodyModel fit_shapes(const BodyModel& body, ShapeScorer& score, const ShapeFitOptions& o, ShapeFitReport* report,
                     const BodyModel* bounds_from) {
  o.validate();
  constexpr double kUsableShare = 0.9;  // of the best frame's IoU
  std::vector<int> links;
  for (int l = 0; l < body.link_count(); ++l)
    if (body.links()[std::size_t(l)].shape) links.push_back(l);
  int evaluations = 0;
  std::vector<SuperEllipsoid> start, cur;
  for (const int l : links) {
    start.push_back(*body.links()[std::size_t(l)].shape);
    if (bounds_from) {
      if (l >= bounds_from->link_count() || !bounds_from->links()[std::size_t(l)].shape)
        throw Error(fmt::format("shape fit: body '{}' has no shape on link {}", bounds_from->name(), l));
      start.back() = *bounds_from->links()[std::size_t(l)].shape;
    }
    cur.push_back(*body.links()[std::size_t(l)].shape);
  }
  // Round cross-sections (equal cross semi-axes) stay round.
  std::vector<std::vector<Move>> moves(links.size());
  for (std::size_t i = 0; i < links.size(); ++i) {
    if (start[i].semi_axes.x() == start[i].semi_axes.y()) moves[i] = {Move::Girth};
    else moves[i] = {Move::X, Move::Y};
    moves[i].push_back(Move::Top);
    moves[i].push_back(Move::Bottom);
    if (o.exponents) {
      moves[i].push_back(Move::E1);
      moves[i].push_back(Move::E2);
    }
  }
  // Each part is fitted on the better half of the frames for it: those where most of its own
  // voxels are foreground. A frame where its tracked pose is off would pull it thinner and
  // shorter (less of a misplaced part lies outside the hull), whatever its true size.
  // Only frames the body explains nearly as well as the best one count: a frame where the
  // tracker had lost the subject (a run's first fast strides, say) would fit shapes to a wrong
  // pose.
  std::vector<double> frame_iou;
  score.frame_iou(cur, frame_iou);
  const double best_frame = *std::max_element(frame_iou.begin(), frame_iou.end());
  std::vector<std::size_t> usable;
  for (std::size_t f = 0; f < frame_iou.size(); ++f)
    if (frame_iou[f] >= kUsableShare * best_frame) usable.push_back(f);
  std::vector<std::vector<std::size_t>> subset(links.size());
  for (std::size_t i = 0; i < links.size(); ++i) {
    std::vector<std::pair<double, std::size_t>> p;
    std::vector<SuperEllipsoid> core = cur;
    core[i].semi_axes *= 1 - o.max_change;
    for (const std::size_t f : usable) p.emplace_back(score.part_precision(i, f, core), f);
    std::stable_sort(p.begin(), p.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    const std::size_t keep = std::max<std::size_t>(1, (p.size() + 1) / 2);
    for (std::size_t k = 0; k < keep; ++k) subset[i].push_back(p[k].second);
    if (p[keep - 1].first < o.min_precision) moves[i].clear();
    if (!o.links.empty() &&
        std::find(o.links.begin(), o.links.end(), body.links()[std::size_t(links[i])].name) == o.links.end())
      moves[i].clear();
    std::sort(subset[i].begin(), subset[i].end());
  }
  const double before = score.mean(cur), iou_before = score.iou(cur);
  std::vector<double> base, cand, delta;
  // The candidate's gain over the current body: the per-frame changes summed without the
  // quarter of frames at either end (a few frames with a misplaced part do not decide).
  constexpr double kTrim = 0.25;
  auto gain = [&](const std::vector<double>& b, const std::vector<double>& c) {
    delta.resize(b.size());
    for (std::size_t f = 0; f < b.size(); ++f) delta[f] = c[f] - b[f];
    std::sort(delta.begin(), delta.end());
    const std::size_t cut = std::size_t(kTrim * double(delta.size()));
    double sum = 0;
    for (std::size_t f = cut; f + cut < delta.size(); ++f) sum += delta[f];
    return sum;
  };
  for (const double step : {0.08, 0.04, 0.02, 0.01}) {
    for (int sweep = 0; sweep < 6; ++sweep) {
      bool improved = false;
      for (std::size_t i = 0; i < links.size(); ++i) {
        if (moves[i].empty()) continue;
        score.per_frame(cur, subset[i], base);
        ++evaluations;
        for (const Move mv : moves[i])
          for (const double d : {step, -step}) {
            SuperEllipsoid s = cur[i];
            if (!apply(mv, d, start[i], o.max_change, s)) continue;
            const SuperEllipsoid keep = cur[i];
            cur[i] = s;
            score.per_frame(cur, subset[i], cand);
            ++evaluations;
            if (gain(base, cand) > 1e-12) {
              base = cand;
              improved = true;
              break;  // this coordinate moved; the opposite step would undo it
            }
            cur[i] = keep;
          }
      }
      if (!improved) break;
    }
  }
  const double best = score.mean(cur);
  const std::string suffix = " (calibrated)";  // once, however many rounds
  BodyModel fitted = body.name().ends_with(suffix) ? body : body.renamed(body.name() + suffix);
  for (std::size_t i = 0; i < links.size(); ++i) fitted = fitted.with_shape(links[i], cur[i]);
  if (report) {
    report->score_before = before;
    report->score_after = best;
    report->iou_before = iou_before;
    report->iou_after = score.iou(cur);
    report->evaluations = evaluations;
    report->frames_used = int(usable.size());
    report->parts.clear();
    for (std::size_t i = 0; i < links.size(); ++i)
      report->parts.push_back({body.links()[std::size_t(links[i])].name, start[i], cur[i]});
  }
  return fitted;
}

}  // namespace mocap::likelihood
