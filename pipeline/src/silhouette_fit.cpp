#include "mocap/pipeline/silhouette_fit.h"

#include "mocap/error.h"
#include "mocap/likelihood/posed_shape.h"

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace mocap::pipeline {

namespace {

int reduction(int width, int max_width) { return std::max(1, (width + max_width - 1) / max_width); }

// The squared radii of a ball inside the solid and of one around it, in normalised coordinates:
// g = F^(e1/2) is a norm with |q| / C <= g(q) <= K |q| (K = s.norm_bound(), C = s.radius_bound()),
// with a margin far above rounding.
std::pair<double, double> ball_bounds(const SuperEllipsoid& s) {
  const double K = s.norm_bound(), C = s.radius_bound();
  return {(1.0 - 1e-9) / (K * K), std::min(3.0, C * C * (1.0 + 1e-9))};
}

// Whether the ray o + t d (t > 0, normalised coordinates q = diag(1/a) local) meets the solid
// F <= 1.
bool ray_hits(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const SuperEllipsoid& s, double inner2,
              double outer2) {
  const double dd = d.squaredNorm(), b = o.dot(d);
  if (b >= 0 || dd <= 0) return false;                  // the shape is behind the camera
  const double closest = o.squaredNorm() - b * b / dd;  // the ray's squared distance to 0
  if (s.is_ellipsoid()) return closest <= 1.0;
  // The solid lies in the cube |q|_inf <= 1 and in the ball of squared radius outer2, and
  // contains the ball of squared radius inner2 (ball_bounds()).
  if (closest > outer2) return false;
  if (closest <= inner2) return true;
  // The ray's chord of the cube: the minimum of F on it decides.
  const double tc = -b / dd, h = std::sqrt((outer2 - closest) / dd);
  double lo = tc - h, hi = tc + h;
  for (int m = 0; m < 3; ++m) {
    if (d[m] == 0.0) {
      if (std::abs(o[m]) > 1.0) return false;
      continue;
    }
    const double t0 = (-1.0 - o[m]) / d[m], t1 = (1.0 - o[m]) / d[m];
    lo = std::max(lo, std::min(t0, t1));
    hi = std::min(hi, std::max(t0, t1));
  }
  if (lo > hi) return false;
  // F is convex along the ray (F = g^(2/e1), g = F^(e1/2) a norm, 2/e1 >= 1), so each probe's
  // tangent lies below it. Kelley's cutting planes: the tangents at the ends of [a, b], where the
  // slope is < 0 at a and > 0 at b, meet below the minimum of F on [a, b]. The ray misses as soon
  // as that bound is over 1, and hits as soon as a probe (at the tangents' meeting point) is
  // inside. The slopes cost no power function beyond F's own: d|v|^e/dt = e |v|^e / v dv/dt.
  const double p = 2.0 / s.e2, sz = 2.0 / s.e1, r = s.e2 / s.e1;
  auto probe = [&](double t, double& F, double& dF) {
    const Eigen::Vector3d q = o + t * d;
    auto term = [](double v, double dv, double e, double& val) {
      val = SuperEllipsoid::power(std::abs(v), e);
      return v != 0.0 ? e * val / v * dv : 0.0;  // at 0 the slope is 0 (e > 1) or 0 is a subgradient (e = 1)
    };
    double X, Y, Z;
    const double dX = term(q.x(), d.x(), p, X), dY = term(q.y(), d.y(), p, Y), dZ = term(q.z(), d.z(), sz, Z);
    const double S = X + Y;
    double T = S, dT = dX + dY;
    if (r != 1.0) {
      T = SuperEllipsoid::power(S, r);
      dT = S > 0 ? r * T / S * dT : 0.0;
    }
    F = T + Z;
    dF = dT + dZ;
  };
  double ta = lo, tb = hi, Fa, Da, Fb, Db;
  probe(ta, Fa, Da);
  if (Fa <= 1.0) return true;
  if (Da >= 0) return false;  // F rises from ta: its minimum on [ta, tb] is F(ta) > 1
  probe(tb, Fb, Db);
  if (Fb <= 1.0) return true;
  if (Db <= 0) return false;
  for (int it = 0; it < 60; ++it) {
    double t = (Fb - Fa + Da * ta - Db * tb) / (Da - Db);
    if (!(t > ta && t < tb)) t = 0.5 * (ta + tb);
    if (Fa + Da * (t - ta) > 1.0 + 1e-12) return false;
    double Ft, Dt;
    probe(t, Ft, Dt);
    if (Ft <= 1.0) return true;
    if (Dt < 0) {
      ta = t;
      Fa = Ft;
      Da = Dt;
    } else if (Dt > 0) {
      tb = t;
      Fb = Ft;
      Db = Dt;
    } else {
      return false;  // the minimum, over 1
    }
    if (tb - ta <= 1e-12 * (hi - lo)) return false;
  }
  return false;
}

// The reduced-image rectangle that holds the view of the box c + R [-a, a] (all of the image
// when a corner is behind the camera), widened by 2 pixels.
cv::Rect corners_view(const Camera& cam, int w, int h, int k, const Eigen::Vector3d& c, const Eigen::Matrix3d& R,
                      const Eigen::Vector3d& a) {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d p =
        c + R * Eigen::Vector3d(i & 1 ? a.x() : -a.x(), i & 2 ? a.y() : -a.y(), i & 4 ? a.z() : -a.z());
    if (cam.to_camera(p).z() <= 0.05) return {0, 0, w, h};
    const Eigen::Vector2d px = (cam.project(p) + Eigen::Vector2d::Constant(0.5)) / double(k);
    x0 = std::min(x0, px.x());
    y0 = std::min(y0, px.y());
    x1 = std::max(x1, px.x());
    y1 = std::max(y1, px.y());
  }
  const int a0 = std::max(0, int(std::floor(x0)) - 2), c0 = std::min(w, int(std::ceil(x1)) + 3);
  const int b0 = std::max(0, int(std::floor(y0)) - 2), d0 = std::min(h, int(std::ceil(y1)) + 3);
  return a0 < c0 && b0 < d0 ? cv::Rect(a0, b0, c0 - a0, d0 - b0) : cv::Rect();
}

// The same for the world-aligned box [lo, hi].
cv::Rect box_view(const Camera& cam, int w, int h, int k, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return corners_view(cam, w, h, k, 0.5 * (lo + hi), Eigen::Matrix3d::Identity(), 0.5 * (hi - lo));
}

// The world box around the shapes of `links` (posed by `poses`) widened by `margin`.
std::pair<Eigen::Vector3d, Eigen::Vector3d> body_box(const BodyModel& body, const std::vector<int>& links,
                                                     const std::vector<LinkPose>& poses, double margin) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const int l : links) {
    const likelihood::PosedShape s = likelihood::posed(*body.links()[std::size_t(l)].shape, poses[std::size_t(l)]);
    lo = lo.cwiseMin(s.c - s.half_extent());
    hi = hi.cwiseMax(s.c + s.half_extent());
  }
  return {lo - Eigen::Vector3d::Constant(margin), hi + Eigen::Vector3d::Constant(margin)};
}

// A part's pixels in one camera: the rectangle r, and r.area() flags.
struct PixelSpan {
  const cv::Rect& r;
  const std::vector<std::uint8_t>& hit;
};

// Adds (sign 1) or removes (-1) a part's pixels to `count` (the parts covering each pixel of
// `roi`), and to the silhouette's pixel count s and its count within the mask: a pixel joins or
// leaves the silhouette only where its count goes from or to 0.
void add_coverage(std::vector<std::uint8_t>& count, const cv::Rect& roi, const cv::Mat& mask, PixelSpan px, int sign,
                  std::int64_t& s, std::int64_t& sm) {
  std::size_t i = 0;
  for (int y = px.r.y; y < px.r.y + px.r.height; ++y) {
    std::uint8_t* n = count.data() + std::size_t(y - roi.y) * std::size_t(roi.width) + std::size_t(px.r.x - roi.x);
    const std::uint8_t* mm = mask.ptr<std::uint8_t>(y) + px.r.x;
    for (int x = 0; x < px.r.width; ++x, ++i) {
      if (!px.hit[i]) continue;
      const bool was = n[x] != 0;
      n[x] = std::uint8_t(n[x] + sign);
      const int d = int(n[x] != 0) - int(was);
      s += d;
      sm += d * (mm[x] != 0);
    }
  }
}

// What s and sm (add_coverage) would become if the parts' pixels `removed` left `count` and
// `added` came, counted over those pixels only; `count` is left as it is.
void totals_with(const std::vector<std::uint8_t>& count, const cv::Rect& roi, const cv::Mat& mask,
                 std::span<const PixelSpan> removed, std::span<const PixelSpan> added, std::int64_t& s,
                 std::int64_t& sm) {
  cv::Rect u;
  for (const PixelSpan& px : removed) u |= px.r;
  for (const PixelSpan& px : added) u |= px.r;
  if (u.area() <= 0) return;
  thread_local std::vector<int> delta;
  delta.assign(std::size_t(u.area()), 0);
  auto acc = [&](const PixelSpan& px, int sign) {
    std::size_t i = 0;
    for (int y = px.r.y; y < px.r.y + px.r.height; ++y) {
      int* d = delta.data() + std::size_t(y - u.y) * std::size_t(u.width) + std::size_t(px.r.x - u.x);
      for (int x = 0; x < px.r.width; ++x, ++i) d[x] += sign * px.hit[i];
    }
  };
  for (const PixelSpan& px : removed) acc(px, -1);
  for (const PixelSpan& px : added) acc(px, 1);
  std::size_t i = 0;
  for (int y = u.y; y < u.y + u.height; ++y) {
    const std::uint8_t* n = count.data() + std::size_t(y - roi.y) * std::size_t(roi.width) + std::size_t(u.x - roi.x);
    const std::uint8_t* mm = mask.ptr<std::uint8_t>(y) + u.x;
    for (int x = 0; x < u.width; ++x, ++i) {
      if (!delta[i]) continue;
      const int d = int(n[x] + delta[i] != 0) - int(n[x] != 0);
      s += d;
      sm += d * (mm[x] != 0);
    }
  }
}

}  // namespace

namespace detail {

RayView ray_view(const Camera& cam, int max_width) {
  RayView v;
  v.k = reduction(cam.width, max_width);
  v.w = cam.width / v.k;
  v.h = cam.height / v.k;
  v.centre = cam.centre();
  v.rays.resize(std::size_t(v.w) * std::size_t(v.h));
  for (int y = 0; y < v.h; ++y)
    for (int x = 0; x < v.w; ++x) {
      const Eigen::Vector2d full(x * v.k + v.k / 2, y * v.k + v.k / 2);
      v.rays[std::size_t(y) * std::size_t(v.w) + std::size_t(x)] =
          cam.pixel_ray(full).direction.normalized().cast<float>();
    }
  return v;
}

}  // namespace detail

namespace {

// The pixels of camera `cam` (reduced view v) within `roi` that shape s on `link` covers: r, the
// rectangle of its box's view, and hit, r.area() flags.
void cast_part(const Camera& cam, const detail::RayView& v, const SuperEllipsoid& s, const LinkPose& link,
               const cv::Rect& roi, cv::Rect& r, std::vector<std::uint8_t>& hit) {
  const likelihood::PosedShape ps = likelihood::posed(s, link);
  r = corners_view(cam, v.w, v.h, v.k, ps.c, ps.Rt.transpose(), s.semi_axes) & roi;
  hit.assign(std::size_t(std::max(r.area(), 0)), 0);
  if (r.area() <= 0) return;
  const Eigen::Matrix3d A = s.semi_axes.cwiseInverse().asDiagonal() * ps.Rt;
  const Eigen::Vector3d o = A * (v.centre - ps.c);
  const auto [inner2, outer2] = ball_bounds(s);
  std::size_t k = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x, ++k)
      hit[k] =
          ray_hits(o, A * v.rays[std::size_t(y) * std::size_t(v.w) + std::size_t(x)].cast<double>(), s, inner2, outer2);
}

}  // namespace

cv::Mat reduced_mask(const cv::Mat& mask, int max_width) {
  if (mask.empty()) return {};
  // Point samples: reduced pixel (u, v) is full-size pixel (u k + k/2, v k + k/2), the pixel
  // whose ray the scorer casts (an area average would tie at half coverage and lean one way).
  const int k = reduction(mask.cols, max_width), w = mask.cols / k, h = mask.rows / k;
  cv::Mat out(h, w, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      out.at<std::uint8_t>(y, x) = mask.at<std::uint8_t>(y * k + k / 2, x * k + k / 2) ? 255 : 0;
  return out;
}

SilhouetteScorer::SilhouetteScorer(const BodyModel& body, const std::vector<Camera>& cameras,
                                   std::span<const Eigen::VectorXd> poses,
                                   const std::vector<std::vector<cv::Mat>>& masks, int max_width, double margin)
    : cameras_(cameras), masks_(masks) {
  if (poses.size() != masks.size())
    throw Error(fmt::format("silhouette fit: {} poses for {} frames of masks", poses.size(), masks.size()));
  if (poses.empty()) throw Error("silhouette fit: no frames");
  for (int l = 0; l < body.link_count(); ++l)
    if (body.links()[std::size_t(l)].shape) links_.push_back(l);
  for (const Camera& cam : cameras_) views_.push_back(detail::ray_view(cam, max_width));
  for (std::size_t f = 0; f < poses.size(); ++f) {
    body.check_pose(poses[f], "silhouette fit");
    if (masks_[f].size() != cameras_.size())
      throw Error(
          fmt::format("silhouette fit: frame {} has {} masks for {} cameras", f, masks_[f].size(), cameras_.size()));
    Frame fr;
    fr.links = body.forward(poses[f]);
    const auto [lo, hi] = body_box(body, links_, fr.links, margin);
    for (std::size_t c = 0; c < cameras_.size(); ++c) {
      const View& v = views_[c];
      const cv::Mat& m = masks_[f][c];
      if (!m.empty() && (m.cols != v.w || m.rows != v.h || m.type() != CV_8U))
        throw Error(fmt::format("silhouette fit: frame {} camera '{}': mask {}x{}, expected {}x{} (reduced_mask)", f,
                                cameras_[c].name, m.cols, m.rows, v.w, v.h));
      fr.mask.push_back(m.empty() ? nullptr : &m);
      const cv::Rect roi = m.empty() ? cv::Rect() : box_view(cameras_[c], v.w, v.h, v.k, lo, hi);
      fr.roi.push_back(roi);
      fr.mask_in_roi.push_back(roi.area() > 0 ? cv::countNonZero(m(roi)) : 0);
    }
    fr.cache.resize(cameras_.size() * links_.size() * 2);
    frames_.push_back(std::move(fr));
  }
}

namespace {

bool same_shape(const SuperEllipsoid& a, const SuperEllipsoid& b) {
  return a.centre == b.centre && a.semi_axes == b.semi_axes && a.e1 == b.e1 && a.e2 == b.e2;
}

}  // namespace

const SilhouetteScorer::PartPixels& SilhouetteScorer::pixels(Frame& fr, std::size_t c, std::size_t part,
                                                             const SuperEllipsoid& s) {
  PartPixels* slot = &fr.cache[(c * links_.size() + part) * 2];
  auto same = [&](const PartPixels& p) { return p.valid && same_shape(p.shape, s); };
  PartPixels& out = same(slot[0])   ? slot[0]
                    : same(slot[1]) ? slot[1]
                                    : (slot[0].used <= slot[1].used ? slot[0] : slot[1]);
  out.used = ++fr.tick;
  if (same(out)) return out;
  out.valid = true;
  out.shape = s;
  cast_part(cameras_[c], views_[c], s, fr.links[std::size_t(links_[part])], fr.roi[c], out.r, out.hit);
  return out;
}

void SilhouetteScorer::cover(Frame& fr, std::size_t c, const PartPixels& px, int sign) {
  Coverage& cov = fr.cover[c];
  add_coverage(cov.count, fr.roi[c], *fr.mask[c], {px.r, px.hit}, sign, cov.s, cov.sm);
}

void SilhouetteScorer::commit(Frame& fr, std::size_t part, const SuperEllipsoid& s) {
  for (std::size_t c = 0; c < cameras_.size(); ++c) {
    if (fr.roi[c].area() <= 0) continue;
    cover(fr, c, pixels(fr, c, part, fr.base[part]), -1);  // the old shape's pixels leave
    cover(fr, c, pixels(fr, c, part, s), 1);               // the new one's come
  }
  fr.base[part] = s;
}

void SilhouetteScorer::sync(Frame& fr, const std::vector<SuperEllipsoid>& shapes) {
  if (fr.base.size() != shapes.size()) {
    // The first score: every part added to empty counts.
    fr.base = shapes;
    fr.cover.assign(cameras_.size(), Coverage{});
    for (std::size_t c = 0; c < cameras_.size(); ++c) {
      if (fr.roi[c].area() <= 0) continue;
      fr.cover[c].count.assign(std::size_t(fr.roi[c].area()), 0);
      for (std::size_t p = 0; p < shapes.size(); ++p) cover(fr, c, pixels(fr, c, p, shapes[p]), 1);
    }
    return;
  }
  for (std::size_t p = 0; p < shapes.size(); ++p)
    if (!same_shape(fr.base[p], shapes[p])) commit(fr, p, shapes[p]);
}

double SilhouetteScorer::score(Frame& fr, const std::vector<SuperEllipsoid>& shapes) {
  if (fr.base.empty()) sync(fr, shapes);
  // A part asked for with the same shape as last time, not the base's, joins the base (a
  // fit's step that was kept); so does every change but the last few of a body changed whole.
  std::vector<std::size_t> changed;
  for (std::size_t p = 0; p < shapes.size(); ++p) {
    if (same_shape(fr.base[p], shapes[p])) continue;
    if (fr.last.size() == shapes.size() && same_shape(fr.last[p], shapes[p])) commit(fr, p, shapes[p]);
    else changed.push_back(p);
  }
  constexpr std::size_t kMaxChanged = 2;
  while (changed.size() > kMaxChanged) {
    commit(fr, changed.front(), shapes[changed.front()]);
    changed.erase(changed.begin());
  }
  fr.last = shapes;
  double inter = 0, uni = 0;
  for (std::size_t c = 0; c < cameras_.size(); ++c) {
    const cv::Rect roi = fr.roi[c];
    if (roi.area() <= 0) continue;
    const Coverage& cov = fr.cover[c];
    std::int64_t s = cov.s, sm = cov.sm;
    if (!changed.empty()) {
      // Over the changed parts' old and new pixels: each pixel's count with the changes.
      std::vector<PixelSpan> old_px, new_px;
      for (const std::size_t p : changed) {
        const PartPixels& o = pixels(fr, c, p, fr.base[p]);  // the base first: it stays cached
        old_px.push_back({o.r, o.hit});
      }
      for (const std::size_t p : changed) {
        const PartPixels& n = pixels(fr, c, p, shapes[p]);
        new_px.push_back({n.r, n.hit});
      }
      totals_with(cov.count, roi, *fr.mask[c], old_px, new_px, s, sm);
    }
    inter += double(sm);
    uni += double(s + fr.mask_in_roi[c] - sm);
  }
  return uni > 0 ? inter / uni : 0.0;
}

void SilhouetteScorer::check_shapes(const std::vector<SuperEllipsoid>& shapes) const {
  if (shapes.size() != links_.size())
    throw Error(fmt::format("silhouette fit: {} shapes for a body of {} shaped links", shapes.size(), links_.size()));
}

void SilhouetteScorer::per_frame(const std::vector<SuperEllipsoid>& shapes, const std::vector<std::size_t>& subset,
                                 std::vector<double>& out) {
  check_shapes(shapes);
  const std::size_t n = subset.empty() ? frames_.size() : subset.size();
  for (const std::size_t f : subset)
    if (f >= frames_.size()) throw Error(fmt::format("silhouette fit: frame {} of {}", f, frames_.size()));
  out.assign(n, 0.0);
  // Frames are independent (each has its own caches and counts); out[k] in subset's order.
  tbb::parallel_for(std::size_t(0), n,
                    [&](std::size_t k) { out[k] = score(frames_[subset.empty() ? k : subset[k]], shapes); });
}

double SilhouetteScorer::part_precision(std::size_t part, std::size_t frame,
                                        const std::vector<SuperEllipsoid>& shapes) {
  if (frame >= frames_.size()) throw Error(fmt::format("silhouette fit: frame {} of {}", frame, frames_.size()));
  if (part >= links_.size()) throw Error(fmt::format("silhouette fit: part {} of {}", part, links_.size()));
  check_shapes(shapes);
  std::int64_t own = 0, in = 0;
  Frame& fr = frames_[frame];
  sync(fr, shapes);
  for (std::size_t c = 0; c < cameras_.size(); ++c) {
    const cv::Rect roi = fr.roi[c];
    if (roi.area() <= 0) continue;
    // This part's pixels where no other part projects: its count there is 1.
    const PartPixels& px = pixels(fr, c, part, shapes[part]);
    const std::uint8_t* count = fr.cover[c].count.data();
    const cv::Mat& m = *fr.mask[c];
    std::size_t i = 0;
    for (int y = px.r.y; y < px.r.y + px.r.height; ++y)
      for (int x = px.r.x; x < px.r.x + px.r.width; ++x, ++i) {
        const bool mine =
            px.hit[i] && count[std::size_t(y - roi.y) * std::size_t(roi.width) + std::size_t(x - roi.x)] == 1;
        own += mine;
        in += mine & (m.at<std::uint8_t>(y, x) != 0);
      }
  }
  return own > 0 ? double(in) / double(own) : 0.0;
}

PoseRefineOptions PoseRefineOptions::from_config(const Config& t) {
  PoseRefineOptions o;
  o.enabled = t.get<bool>("pose", o.enabled);
  o.max_width = int(t.get_in_range("max_width", std::int64_t(o.max_width), 16, 4096));
  o.rounds = int(t.get_in_range("rounds", std::int64_t(o.rounds), 1, 12));
  o.step_deg = t.get_in_range("step_deg", o.step_deg, 0.01, 45.0);
  o.step_m = t.get_in_range("step_m", o.step_m, 0.0001, 0.5);
  o.margin = t.get_in_range("margin", o.margin, 0.0, 2.0);
  o.feedback = t.get<bool>("feedback", o.feedback);
  return o;
}

PoseRefiner::PoseRefiner(const BodyModel& body, const std::vector<Camera>& cameras, const PoseRefineOptions& options,
                         int threads)
    : body_(body),
      cameras_(cameras),
      o_(options),
      arena_(std::make_unique<tbb::task_arena>(threads > 0 ? threads : tbb::info::default_concurrency())) {
  for (const Camera& cam : cameras_) views_.push_back(detail::ray_view(cam, o_.max_width));
  for (int l = 0; l < body.link_count(); ++l)
    if (body.links()[std::size_t(l)].shape) links_.push_back(l);
}

namespace {

bool same_link(const LinkPose& a, const LinkPose& b) { return a.R == b.R && a.p == b.p; }

struct Pixels {
  cv::Rect r;
  std::vector<std::uint8_t> hit;
};

// One camera's part of a refinement: the reduced mask, the ROI, the body's pixels and counts.
struct CamState {
  cv::Mat mask;
  cv::Rect roi;
  std::int64_t mask_in_roi = 0, s = 0, sm = 0;  // |M ∩ roi|, |S|, |S ∩ M|
  std::vector<std::uint8_t> count;              // parts covering each ROI pixel
  std::vector<Pixels> parts;                    // per shaped link
  // A candidate's: the changed parts' new pixels, and the totals with them.
  std::vector<Pixels> next;
  std::int64_t next_s = 0, next_sm = 0;

  void add(const Pixels& px, int sign) { add_coverage(count, roi, mask, {px.r, px.hit}, sign, s, sm); }
  // The totals if the parts `changed` had the pixels `next` (same order).
  void try_change(const std::vector<std::size_t>& changed) {
    next_s = s;
    next_sm = sm;
    std::vector<PixelSpan> old_px, new_px;
    for (std::size_t k = 0; k < changed.size(); ++k) {
      old_px.push_back({parts[changed[k]].r, parts[changed[k]].hit});
      new_px.push_back({next[k].r, next[k].hit});
    }
    totals_with(count, roi, mask, old_px, new_px, next_s, next_sm);
  }
};

}  // namespace

PoseRefiner::~PoseRefiner() = default;

PoseRefiner::Result PoseRefiner::refine(const Eigen::VectorXd& pose, const std::vector<cv::Mat>& masks) const {
  Result res;
  arena_->execute([&] { res = refine_in(pose, masks); });
  return res;
}

PoseRefiner::Result PoseRefiner::refine_in(const Eigen::VectorXd& pose, const std::vector<cv::Mat>& masks) const {
  body_.check_pose(pose, "silhouette refinement");
  if (masks.size() != cameras_.size())
    throw Error(fmt::format("silhouette refinement: {} masks for {} cameras", masks.size(), cameras_.size()));
  Result res;
  Eigen::VectorXd q = body_.clamp(pose);
  std::vector<LinkPose> links = body_.forward(q);
  const std::size_t P = links_.size(), C = cameras_.size();
  auto shape = [&](std::size_t p) -> const SuperEllipsoid& { return *body_.links()[std::size_t(links_[p])].shape; };

  // The ROIs: the view of the starting body's box, widened by the margin.
  const auto [lo, hi] = body_box(body_, links_, links, o_.margin);
  std::vector<CamState> cams(C);
  std::vector<std::size_t> active;
  for (std::size_t c = 0; c < C; ++c) {
    const Camera& cam = cameras_[c];
    const detail::RayView& v = views_[c];
    if (masks[c].empty()) continue;
    if (masks[c].cols != cam.width || masks[c].rows != cam.height || masks[c].type() != CV_8U)
      throw Error(fmt::format("silhouette refinement: camera '{}': mask {}x{}, expected {}x{}", cam.name, masks[c].cols,
                              masks[c].rows, cam.width, cam.height));
    CamState& cs = cams[c];
    cs.mask = reduced_mask(masks[c], o_.max_width);
    cs.roi = box_view(cam, v.w, v.h, v.k, lo, hi);
    if (cs.roi.area() <= 0) continue;
    cs.mask_in_roi = cv::countNonZero(cs.mask(cs.roi));
    cs.count.assign(std::size_t(cs.roi.area()), 0);
    active.push_back(c);
  }
  if (active.empty()) {
    res.pose = q;
    return res;
  }
  tbb::parallel_for(std::size_t(0), active.size(), [&](std::size_t a) {
    const std::size_t c = active[a];
    CamState& cs = cams[c];
    cs.parts.resize(P);
    for (std::size_t p = 0; p < P; ++p) {
      cast_part(cameras_[c], views_[c], shape(p), links[std::size_t(links_[p])], cs.roi, cs.parts[p].r,
                cs.parts[p].hit);
      cs.add(cs.parts[p], 1);
    }
  });
  auto iou = [&](bool next) {
    double inter = 0, uni = 0;
    for (const std::size_t c : active) {
      const CamState& cs = cams[c];
      const std::int64_t s = next ? cs.next_s : cs.s, sm = next ? cs.next_sm : cs.sm;
      inter += double(sm);
      uni += double(s + cs.mask_in_roi - sm);
    }
    return uni > 0 ? inter / uni : 0.0;
  };
  double best = iou(false);
  res.iou_before = best;
  ++res.scored;

  const double deg = std::numbers::pi / 180.0;
  std::vector<std::size_t> changed;
  for (int round = 0; round < o_.rounds; ++round) {
    const double scale = std::ldexp(1.0, -round);
    for (int d = 0; d < body_.dof_count(); ++d) {
      const Dof& dof = body_.dofs()[std::size_t(d)];
      const double step = scale * (dof.rotational() ? o_.step_deg * deg : o_.step_m);
      // +step, then -step if that did not help; a kept step is tried again in its direction.
      for (int dir : {1, -1}) {
        bool kept = false;
        for (int again = 0; again < 4; ++again) {
          Eigen::VectorXd cand = q;
          cand[d] = std::clamp(q[d] + dir * step, dof.min, dof.max);
          if (cand[d] == q[d]) break;
          const std::vector<LinkPose> cl = body_.forward(cand);
          changed.clear();
          for (std::size_t p = 0; p < P; ++p)
            if (!same_link(cl[std::size_t(links_[p])], links[std::size_t(links_[p])])) changed.push_back(p);
          tbb::parallel_for(std::size_t(0), active.size(), [&](std::size_t a) {
            const std::size_t c = active[a];
            CamState& cs = cams[c];
            cs.next.resize(changed.size());
            for (std::size_t k = 0; k < changed.size(); ++k)
              cast_part(cameras_[c], views_[c], shape(changed[k]), cl[std::size_t(links_[changed[k]])], cs.roi,
                        cs.next[k].r, cs.next[k].hit);
            cs.try_change(changed);
          });
          ++res.scored;
          const double v = iou(true);
          if (!(v > best + 1e-9)) break;
          // Kept: the changed parts' new pixels replace their old ones.
          for (const std::size_t c : active) {
            CamState& cs = cams[c];
            for (std::size_t k = 0; k < changed.size(); ++k) {
              cs.add(cs.parts[changed[k]], -1);
              cs.parts[changed[k]] = std::move(cs.next[k]);
              cs.add(cs.parts[changed[k]], 1);
            }
          }
          best = v;
          q = std::move(cand);
          links = cl;
          ++res.moves;
          kept = true;
        }
        if (kept) break;
      }
    }
  }
  res.iou_after = best;
  res.pose = q;
  return res;
}

}  // namespace mocap::pipeline
