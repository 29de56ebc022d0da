#include "mocap/pipeline/render.h"

#include "mocap/error.h"
#include "mocap/likelihood/posed_shape.h"
#include "mocap/rng.h"

#include "mocap/carve/embree.h"

#include <embree3/rtcore.h>
#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace mocap::pipeline {

namespace {

constexpr unsigned kRoom = 0;  // geometry IDs of the two scenes
constexpr unsigned kSubject = 0;

void check(RTCDevice, const char* what) { carve::embree_check("render", what); }

// ---- the subject: one user primitive per posed shape --------------------------------------

struct SubjectGeometry {
  std::vector<likelihood::PosedShape> shapes;
  std::vector<int> link;  // the link of each shape
};

void shape_bounds(const RTCBoundsFunctionArguments* args) {
  const auto* g = static_cast<const SubjectGeometry*>(args->geometryUserPtr);
  const auto& s = g->shapes[args->primID];
  const Eigen::Vector3d h = s.half_extent() * (1 + 1e-6) + Eigen::Vector3d::Constant(1e-6);
  RTCBounds* b = args->bounds_o;
  b->lower_x = float(s.c.x() - h.x());
  b->lower_y = float(s.c.y() - h.y());
  b->lower_z = float(s.c.z() - h.z());
  b->upper_x = float(s.c.x() + h.x());
  b->upper_y = float(s.c.y() + h.y());
  b->upper_z = float(s.c.z() + h.z());
}

// The ray's first entry into a shape: for ellipsoids in closed form, otherwise the inside-outside
// function sampled across the shape's box and the first crossing refined by bisection.
bool first_entry(const likelihood::PosedShape& s, const Eigen::Vector3d& org, const Eigen::Vector3d& dir, double tmin,
                 double tmax, double& t_hit) {
  const Eigen::Vector3d a = s.shape->semi_axes;
  const Eigen::Vector3d o = s.to_local(org), d = s.Rt * dir;
  if (s.shape->is_ellipsoid()) {
    const Eigen::Vector3d on = o.cwiseQuotient(a), dn = d.cwiseQuotient(a);
    const double A = dn.squaredNorm(), B = on.dot(dn), C = on.squaredNorm() - 1;
    const double disc = B * B - A * C;
    if (disc < 0) return false;
    const double r = std::sqrt(disc);
    double t = (-B - r) / A;
    if (t < tmin) t = (-B + r) / A;  // starting inside: the exit is the first surface
    if (t < tmin || t > tmax) return false;
    t_hit = t;
    return true;
  }
  // The local box [-a, a] (the shape is centred at the origin of to_local).
  double t0 = tmin, t1 = tmax;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-300) {
      if (std::abs(o[k]) > a[k]) return false;
      continue;
    }
    double ta = (-a[k] - o[k]) / d[k], tb = (a[k] - o[k]) / d[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1) return false;
  // Convex shapes (exponents <= 2): the inside-outside function is unimodal along a ray, so a
  // coarse scan, then a golden-section search around its lowest sample, finds whether and
  // where the ray enters; bisection refines the entry.
  auto F = [&](double t) { return s.shape->inside_outside(o + t * d); };
  auto entry = [&](double outside, double in) {
    for (int i = 0; i < 34; ++i) {
      const double mid = 0.5 * (outside + in);
      (F(mid) <= 1.0 ? in : outside) = mid;
    }
    return in;
  };
  if (F(t0) <= 1.0) {
    t_hit = t0;
    return true;
  }
  constexpr int kSteps = 24;
  const double dt = (t1 - t0) / kSteps;
  double best = 1e300;
  int best_k = 0;
  for (int k = 1; k <= kSteps; ++k) {
    const double f = F(t0 + dt * k);
    if (f <= 1.0) {
      t_hit = entry(t0 + dt * (k - 1), t0 + dt * k);
      return true;
    }
    if (f < best) {
      best = f;
      best_k = k;
    }
  }
  constexpr double kGolden = 0.6180339887498949;
  double lo = t0 + dt * (best_k - 1), hi = std::min(t1, t0 + dt * (best_k + 1));
  double x1 = hi - kGolden * (hi - lo), x2 = lo + kGolden * (hi - lo), f1 = F(x1), f2 = F(x2);
  for (int i = 0; i < 40; ++i) {
    if (f1 <= 1.0 || f2 <= 1.0) break;
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - kGolden * (hi - lo);
      f1 = F(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + kGolden * (hi - lo);
      f2 = F(x2);
    }
  }
  if (f1 <= 1.0) {
    t_hit = entry(t0 + dt * (best_k - 1), x1);
    return true;
  }
  if (f2 <= 1.0) {
    t_hit = entry(t0 + dt * (best_k - 1), x2);
    return true;
  }
  return false;
}

void shape_intersect(const RTCIntersectFunctionNArguments* args) {
  if (!args->valid[0]) return;
  const auto* g = static_cast<const SubjectGeometry*>(args->geometryUserPtr);
  const auto& s = g->shapes[args->primID];
  auto* rh = reinterpret_cast<RTCRayHit*>(args->rayhit);
  RTCRay& ray = rh->ray;
  const Eigen::Vector3d org(ray.org_x, ray.org_y, ray.org_z), dir(ray.dir_x, ray.dir_y, ray.dir_z);
  double t;
  if (!first_entry(s, org, dir, ray.tnear, ray.tfar, t)) return;
  // The outward normal: the gradient of the inside-outside function, back in the world.
  const Eigen::Vector3d p = s.to_local(org + t * dir);
  Eigen::Vector3d grad;
  const double h = 1e-5 * s.shape->semi_axes.minCoeff();
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e[k] = h;
    grad[k] = s.shape->inside_outside(p + e) - s.shape->inside_outside(p - e);
  }
  if (!(grad.squaredNorm() > 0)) grad = p;
  const Eigen::Vector3d n = (s.Rt.transpose() * grad).normalized();
  ray.tfar = float(t);
  rh->hit.Ng_x = float(n.x());
  rh->hit.Ng_y = float(n.y());
  rh->hit.Ng_z = float(n.z());
  rh->hit.u = rh->hit.v = 0;
  rh->hit.primID = args->primID;
  rh->hit.geomID = args->geomID;
  rh->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

RTCRayHit make_ray(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  RTCRayHit rh{};
  rh.ray.org_x = float(o.x());
  rh.ray.org_y = float(o.y());
  rh.ray.org_z = float(o.z());
  rh.ray.dir_x = float(d.x());
  rh.ray.dir_y = float(d.y());
  rh.ray.dir_z = float(d.z());
  rh.ray.tnear = 0;
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.mask = ~0u;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

// ---- the room ----------------------------------------------------------------------------

struct Room {
  Eigen::Vector3d lo, hi;
};

// Albedo of a point of the room: floor tiles, walls with a two-scale pattern, a plain ceiling.
double room_albedo(const Room& room, const Eigen::Vector3d& p, int face) {
  constexpr double pi = std::numbers::pi;
  if (face == 0) {  // floor: 0.5 m tiles with a fine grain
    const int checker = (int(std::floor(p.x() / 0.5)) + int(std::floor(p.y() / 0.5))) & 1;
    return (checker ? 0.58 : 0.36) + 0.04 * std::sin(2 * pi * p.x() / 0.07) * std::sin(2 * pi * p.y() / 0.05);
  }
  if (face == 1) return 0.8;  // ceiling
  const double along = face <= 3 ? p.y() : p.x();
  const double panel = 0.5 + 0.12 * std::sin(2 * pi * along / 0.9) * std::sin(2 * pi * p.z() / 1.3);
  const double stripe = std::fmod(std::abs(along - room.lo.x()) + 10, 0.6) < 0.05 ? -0.15 : 0.0;
  const double skirting = p.z() < 0.12 ? -0.2 : 0.0;
  return std::clamp(panel + stripe + skirting, 0.05, 0.95);
}

// Link grey levels: a dark shirt, lighter trousers, skin-coloured head and forearms.
double link_albedo(const BodyModel& body, int link) {
  const std::string& n = body.links()[std::size_t(link)].name;
  if (n.find("head") != std::string::npos) return 0.78;
  if (n.find("forearm") != std::string::npos) return 0.72;
  if (n.find("thigh") != std::string::npos || n.find("shin") != std::string::npos || n == "pelvis") return 0.30;
  return 0.18;
}

}  // namespace

struct SubjectRenderer::Impl {
  std::vector<Camera> cams;
  RenderOptions options;
  RTCDevice device = nullptr;
  Room room;
  std::vector<cv::Mat> background;
  mutable tbb::task_arena arena;

  explicit Impl(int threads) : arena(threads > 0 ? threads : tbb::task_arena::automatic) {}

  void add_noise(cv::Mat& img, std::uint64_t seed, int frame, int camera) const {
    if (!(options.noise_sigma > 0)) return;
    for (int v = 0; v < img.rows; ++v) {
      Rng rng(seed, std::uint64_t(std::int64_t(frame)), rng_stage(RngStep::User, 3),
              std::uint64_t(camera) * 65536 + std::uint64_t(v));
      auto* row = img.ptr<std::uint8_t>(v);
      for (int u = 0; u < img.cols; ++u)
        row[u] = cv::saturate_cast<std::uint8_t>(double(row[u]) + options.noise_sigma * rng.normal());
    }
  }
};

SubjectRenderer::SubjectRenderer(std::vector<Camera> cameras, RenderOptions options)
    : impl_(std::make_unique<Impl>(options.threads)) {
  Impl& I = *impl_;
  if (cameras.empty()) throw Error("render: no cameras");
  if (!(options.noise_sigma >= 0 && std::isfinite(options.noise_sigma)))
    throw Error(fmt::format("render: sensor noise {} must be a non-negative number", options.noise_sigma));
  I.cams = std::move(cameras);
  I.options = options;
  I.device = carve::embree_device();
  Eigen::Vector3d lo = I.cams[0].centre(), hi = lo;
  for (const auto& c : I.cams) {
    lo = lo.cwiseMin(c.centre());
    hi = hi.cwiseMax(c.centre());
  }
  I.room = {Eigen::Vector3d(lo.x() - 0.4, lo.y() - 0.4, 0.0),
            Eigen::Vector3d(hi.x() + 0.4, hi.y() + 0.4, hi.z() + 0.6)};
  // The room's six faces as twelve triangles: floor, ceiling, x-, x+, y-, y+.
  const Eigen::Vector3d a = I.room.lo, b = I.room.hi;
  const Eigen::Vector3d v[8] = {{a.x(), a.y(), a.z()}, {b.x(), a.y(), a.z()}, {b.x(), b.y(), a.z()},
                                {a.x(), b.y(), a.z()}, {a.x(), a.y(), b.z()}, {b.x(), a.y(), b.z()},
                                {b.x(), b.y(), b.z()}, {a.x(), b.y(), b.z()}};
  const unsigned quads[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 3, 7, 4}, {1, 2, 6, 5}, {0, 1, 5, 4}, {3, 2, 6, 7}};
  RTCScene scene = rtcNewScene(I.device);
  RTCGeometry g = rtcNewGeometry(I.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 8));
  auto* ib = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), 12));
  if (!vb || !ib) check(I.device, "allocating the room");
  for (int i = 0; i < 8; ++i)
    for (int k = 0; k < 3; ++k) vb[3 * i + k] = float(v[i][k]);
  for (int f = 0; f < 6; ++f) {
    const unsigned* q = quads[f];
    const unsigned t[6] = {q[0], q[1], q[2], q[0], q[2], q[3]};
    std::copy(t, t + 6, ib + 6 * f);
  }
  rtcCommitGeometry(g);
  rtcAttachGeometryByID(scene, g, kRoom);
  rtcReleaseGeometry(g);
  rtcCommitScene(scene);
  check(I.device, "building the room");
  const Eigen::Vector3d light = Eigen::Vector3d(0.2, -0.3, 1.0).normalized();
  for (const Camera& cam : I.cams) {
    cv::Mat bg(cam.height, cam.width, CV_8U, cv::Scalar(0));
    const Eigen::Vector3d C = cam.centre();
    if (options.room)
      I.arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<int>(0, cam.height), [&](const tbb::blocked_range<int>& rows) {
          RTCIntersectContext ctx;
          for (int y = rows.begin(); y < rows.end(); ++y)
            for (int x = 0; x < cam.width; ++x) {
              const Eigen::Vector3d d = cam.pixel_ray({double(x), double(y)}).direction;
              RTCRayHit rh = make_ray(C, d);
              rtcInitIntersectContext(&ctx);
              rtcIntersect1(scene, &ctx, &rh);
              if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
              const Eigen::Vector3d p = C + double(rh.ray.tfar) * d;
              const Eigen::Vector3d n = Eigen::Vector3d(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
              const double shade = 0.55 + 0.45 * std::abs(n.dot(light));
              bg.at<std::uint8_t>(y, x) =
                  cv::saturate_cast<std::uint8_t>(255 * room_albedo(I.room, p, int(rh.hit.primID / 2)) * shade);
            }
        });
      });
    I.background.push_back(bg);
  }
  rtcReleaseScene(scene);
}

SubjectRenderer::~SubjectRenderer() = default;

const std::vector<Camera>& SubjectRenderer::cameras() const { return impl_->cams; }
const cv::Mat& SubjectRenderer::background(int camera) const { return impl_->background.at(std::size_t(camera)); }

cv::Mat SubjectRenderer::empty_frame(int camera, std::uint64_t seed, int frame) const {
  cv::Mat img = background(camera).clone();
  impl_->add_noise(img, seed, frame, camera);
  return img;
}

RenderedFrame SubjectRenderer::render(const BodyModel& subject, const Eigen::VectorXd& q, std::uint64_t seed,
                                      int frame) const {
  const Impl& I = *impl_;
  subject.check_pose(q, "render");
  SubjectGeometry geo;
  std::vector<LinkPose> lp(std::size_t(subject.link_count()));
  std::vector<int> all;
  for (int l = 0; l < subject.link_count(); ++l)
    if (subject.links()[std::size_t(l)].shape) {
      all.push_back(l);
      geo.link.push_back(l);
    }
  likelihood::pose_shapes(subject, q.data(), all, lp, geo.shapes);
  RTCScene scene = rtcNewScene(I.device);
  RTCGeometry g = rtcNewGeometry(I.device, RTC_GEOMETRY_TYPE_USER);
  rtcSetGeometryUserPrimitiveCount(g, unsigned(geo.shapes.size()));
  rtcSetGeometryUserData(g, &geo);
  rtcSetGeometryBoundsFunction(g, shape_bounds, nullptr);
  rtcSetGeometryIntersectFunction(g, shape_intersect);
  rtcCommitGeometry(g);
  rtcAttachGeometryByID(scene, g, kSubject);
  rtcReleaseGeometry(g);
  rtcCommitScene(scene);
  check(I.device, "building the subject");
  std::vector<double> albedo;
  for (const int l : geo.link) albedo.push_back(link_albedo(subject, l));
  const Eigen::Vector3d light = Eigen::Vector3d(0.2, -0.3, 1.0).normalized();

  RenderedFrame out;
  for (std::size_t c = 0; c < I.cams.size(); ++c) {
    const Camera& cam = I.cams[c];
    cv::Mat mask(cam.height, cam.width, CV_8U, cv::Scalar(0));
    cv::Mat img = I.background[c].clone();
    // Only the pixels whose rays can meet the subject: the box of its shapes' boxes in
    // undistorted image coordinates, its outline carried through the distortion.
    Eigen::Vector2d nlo = Eigen::Vector2d::Constant(1e300), nhi = -nlo;
    bool behind = false;
    for (const auto& s : geo.shapes) {
      const Eigen::Vector3d h = s.half_extent();
      for (int k = 0; k < 8; ++k) {
        const Eigen::Vector3d corner =
            s.c + Eigen::Vector3d(k & 1 ? h.x() : -h.x(), k & 2 ? h.y() : -h.y(), k & 4 ? h.z() : -h.z());
        const Eigen::Vector3d pc = cam.to_camera(corner);
        if (pc.z() <= 1e-6) behind = true;
        const Eigen::Vector2d n(pc.x() / pc.z(), pc.y() / pc.z());
        nlo = nlo.cwiseMin(n);
        nhi = nhi.cwiseMax(n);
      }
    }
    int u0 = 0, u1 = cam.width - 1, v0 = 0, v1 = cam.height - 1;
    if (!behind) {
      double plo_x = 1e300, plo_y = 1e300, phi_x = -1e300, phi_y = -1e300;
      for (int k = 0; k <= 64; ++k) {
        const double s = k / 64.0;
        const Eigen::Vector2d edge[4] = {{nlo.x() + s * (nhi.x() - nlo.x()), nlo.y()},
                                         {nlo.x() + s * (nhi.x() - nlo.x()), nhi.y()},
                                         {nlo.x(), nlo.y() + s * (nhi.y() - nlo.y())},
                                         {nhi.x(), nlo.y() + s * (nhi.y() - nlo.y())}};
        for (const auto& n : edge) {
          const Eigen::Vector2d d = cam.distort(n);
          const double px = cam.fx * (d.x() + cam.skew * d.y()) + cam.cx, py = cam.fy * d.y() + cam.cy;
          plo_x = std::min(plo_x, px);
          phi_x = std::max(phi_x, px);
          plo_y = std::min(plo_y, py);
          phi_y = std::max(phi_y, py);
        }
      }
      u0 = std::max(0, int(std::floor(plo_x)) - 3);
      u1 = std::min(cam.width - 1, int(std::ceil(phi_x)) + 3);
      v0 = std::max(0, int(std::floor(plo_y)) - 3);
      v1 = std::min(cam.height - 1, int(std::ceil(phi_y)) + 3);
    }
    const Eigen::Vector3d C = cam.centre();
    if (u0 <= u1 && v0 <= v1)
      I.arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<int>(v0, v1 + 1), [&](const tbb::blocked_range<int>& rows) {
          RTCIntersectContext ctx;
          for (int y = rows.begin(); y < rows.end(); ++y)
            for (int x = u0; x <= u1; ++x) {
              const Eigen::Vector3d d = cam.pixel_ray({double(x), double(y)}).direction;
              RTCRayHit rh = make_ray(C, d);
              rtcInitIntersectContext(&ctx);
              rtcIntersect1(scene, &ctx, &rh);
              if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
              mask.at<std::uint8_t>(y, x) = 255;
              const Eigen::Vector3d n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
              const double shade = 0.35 + 0.65 * std::max(0.0, n.dot(light));
              img.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(255 * albedo[rh.hit.primID] * shade + 12);
            }
        });
      });
    I.add_noise(img, seed, frame, int(c));
    out.masks.push_back(mask);
    out.images.push_back(img);
  }
  rtcReleaseScene(scene);
  return out;
}

}  // namespace mocap::pipeline
