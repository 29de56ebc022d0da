#include "mocap/likelihood/overlap_likelihood.h"

#include "mocap/config.h"
#include "mocap/error.h"
#include "mocap/likelihood/reference.h"
#include "mocap/likelihood/span_rasterizer.h"

#include <fmt/format.h>

namespace mocap::likelihood {

LikelihoodOptions LikelihoodOptions::from_config(const Config& t) {
  LikelihoodOptions o;
  const std::string mode = t.get_choice("mode", "bidirectional", {"eq8", "bidirectional"});
  o.mode = mode == "eq8" ? Mode::Eq8 : Mode::Bidirectional;
  o.lambda = t.get_in_range("lambda", o.lambda, 0.0, 100.0);
  o.margin = t.get_in_range("margin", o.margin, 0.0, 2.0);
  o.coarse_to_fine = t.get<bool>("coarse_to_fine", false);
  return o;
}

void LikelihoodOptions::validate() const {
  if (!(lambda >= 0) || !std::isfinite(lambda))
    throw Error(fmt::format("likelihood: lambda must be >= 0, got {}", lambda));
  if (!(margin >= 0) || !std::isfinite(margin))
    throw Error(fmt::format("likelihood: margin must be >= 0, got {}", margin));
}

namespace {

struct Scratch final : LikelihoodScratch {
  Scratch(const VoxelGrid& g, int links) : raster(g), link_poses(std::size_t(links)) {
    shapes.reserve(std::size_t(links));
  }
  SpanRasterizer raster;
  std::vector<LinkPose> link_poses;
  std::vector<PosedShape> shapes;
};

}  // namespace

OverlapLikelihood::OverlapLikelihood(const BodyModel& body, const Shbm& shbm, LikelihoodOptions options)
    : body_(body), options_(options) {
  options_.validate();
  std::vector<int> all;
  for (int l = 0; l < body.link_count(); ++l) {
    const auto& link = body.links()[std::size_t(l)];
    if (!link.shape) continue;
    const auto& s = *link.shape;
    if (!(s.semi_axes.minCoeff() > 0) || !s.semi_axes.allFinite())
      throw Error(fmt::format("body '{}': link '{}' has a non-positive semi-axis", body.name(), link.name));
    if (!(s.e1 > 0 && s.e1 <= 2 && s.e2 > 0 && s.e2 <= 2))
      throw Error(fmt::format("body '{}': link '{}' has exponents [{}, {}] outside (0, 2]", body.name(), link.name,
                              s.e1, s.e2));
    all.push_back(l);
  }
  if (all.empty()) throw Error(fmt::format("body '{}' has no link with a shape: nothing to score", body.name()));
  level_links_.push_back(all);
  for (const auto& lv : shbm.levels()) {
    std::vector<int> ls;
    for (int l : lv.links)
      if (body.links()[std::size_t(l)].shape) ls.push_back(l);
    level_links_.push_back(ls);
  }
}

void OverlapLikelihood::set_grid(const VoxelGrid* grid) {
  if (grid && grid_ && !grid->same_shape(*grid_) && !grid->words().empty())
    throw Error("likelihood: a new frame's grid must keep the shape of the previous one");
  if (grid && grid->voxel_count() == 0) throw Error("likelihood: the voxel grid is empty (zero size)");
  grid_ = grid;
  summed_.clear();
  if (grid_ && options_.mode == LikelihoodOptions::Mode::Bidirectional) {
    // S(x, y, z) = the foreground among voxels [0, x) x [0, y) x [0, z), laid out like the grid
    // (z fastest): a running count along each z-row from its bits, then prefix sums over y and
    // over x, each a loop over contiguous arrays.
    const std::size_t nx = std::size_t(grid_->nx()), ny = std::size_t(grid_->ny()), nz = std::size_t(grid_->nz());
    const std::size_t sz = nz + 1, sy = (ny + 1) * sz;
    summed_.assign((nx + 1) * sy, 0);
    for (std::size_t x = 0; x < nx; ++x)
      for (std::size_t y = 0; y < ny; ++y) {
        const std::uint64_t* row = grid_->row(int(x), int(y));
        std::int32_t* out = summed_.data() + (x + 1) * sy + (y + 1) * sz;
        std::int32_t run = 0;
        for (std::size_t z = 0; z < nz; ++z) {
          run += std::int32_t((row[z >> 6] >> (z & 63)) & 1u);
          out[z + 1] = run;
        }
      }
    for (std::size_t x = 1; x <= nx; ++x)
      for (std::size_t y = 1; y <= ny; ++y) {
        std::int32_t* __restrict cur = summed_.data() + x * sy + y * sz;
        const std::int32_t* __restrict prev = cur - sz;
        for (std::size_t z = 0; z < sz; ++z) cur[z] += prev[z];
      }
    for (std::size_t x = 1; x <= nx; ++x) {
      std::int32_t* __restrict cur = summed_.data() + x * sy;
      const std::int32_t* __restrict prev = cur - sy;
      for (std::size_t i = 0; i < sy; ++i) cur[i] += prev[i];
    }
  }
}

std::int64_t OverlapLikelihood::foreground_in_box(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) const {
  const std::size_t sz = std::size_t(grid_->nz()) + 1, sy = (std::size_t(grid_->ny()) + 1) * sz;
  auto at = [&](int x, int y, int z) {
    return std::int64_t(summed_[std::size_t(x) * sy + std::size_t(y) * sz + std::size_t(z)]);
  };
  const int x0 = lo.x(), y0 = lo.y(), z0 = lo.z(), x1 = hi.x() + 1, y1 = hi.y() + 1, z1 = hi.z() + 1;
  return at(x1, y1, z1) - at(x0, y1, z1) - at(x1, y0, z1) - at(x1, y1, z0) + at(x0, y0, z1) + at(x0, y1, z0) +
         at(x1, y0, z0) - at(x0, y0, z0);
}

std::unique_ptr<LikelihoodScratch> OverlapLikelihood::make_scratch() const {
  if (!grid_) throw Error("likelihood: no voxel grid set for this frame");
  return std::make_unique<Scratch>(*grid_, body_.link_count());
}

const std::vector<int>& OverlapLikelihood::links(int level) const {
  if (level < -1 || level + 1 >= int(level_links_.size()))
    throw Error(fmt::format("likelihood: model level {} does not exist (the hierarchy has {})", level,
                            level_links_.size() - 1));
  return level_links_[std::size_t(level + 1)];
}

void OverlapLikelihood::check_pose(const double* q) const {
  for (int i = 0; i < body_.dof_count(); ++i)
    if (!std::isfinite(q[i]))
      throw Error(fmt::format("likelihood: pose value {} ({}) is not finite", i, body_.dofs()[std::size_t(i)].name));
}

OverlapCounts OverlapLikelihood::counts(const double* q, int level, LikelihoodScratch& scratch) const {
  if (!grid_) throw Error("likelihood: no voxel grid set for this frame");
  check_pose(q);
  auto& s = static_cast<Scratch&>(scratch);
  pose_shapes(body_, q, links(level), s.link_poses, s.shapes);
  return s.raster.count(*grid_, s.shapes);
}

OverlapCounts OverlapLikelihood::reference_counts(const double* q, int level) const {
  if (!grid_) throw Error("likelihood: no voxel grid set for this frame");
  check_pose(q);
  std::vector<LinkPose> poses(std::size_t(body_.link_count()));
  std::vector<PosedShape> shapes;
  pose_shapes(body_, q, links(level), poses, shapes);
  return likelihood::reference_counts(*grid_, shapes);
}

double OverlapLikelihood::log_weight(const double* q, int level, LikelihoodScratch& scratch) const {
  const OverlapCounts c = counts(q, level, scratch);
  double lw = eq8_log_weight(c);
  if (options_.mode == LikelihoodOptions::Mode::Bidirectional) {
    const auto& s = static_cast<Scratch&>(scratch);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
    for (const auto& p : s.shapes) {
      lo = lo.cwiseMin(p.c - p.half_extent());
      hi = hi.cwiseMax(p.c + p.half_extent());
    }
    const double m = options_.margin, vs = grid_->voxel_size();
    Eigen::Vector3i ilo, ihi;
    bool empty = false;
    for (int a = 0; a < 3; ++a) {
      ilo[a] = std::max(0, int(std::floor((lo[a] - m - grid_->origin()[a]) / vs)));
      ihi[a] = std::min(grid_->dims()[a] - 1, int(std::floor((hi[a] + m - grid_->origin()[a]) / vs)));
      empty = empty || ilo[a] > ihi[a];
    }
    const std::int64_t near = empty ? 0 : foreground_in_box(ilo, ihi);
    if (near > 0) lw -= options_.lambda * (1.0 - double(c.overlap) / double(near));
  }
  return lw;
}

}  // namespace mocap::likelihood
