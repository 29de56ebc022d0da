#include "mocap/carve/carver.h"

#include "mocap/carve/embree.h"

#include "mocap/config.h"
#include "mocap/error.h"
#include "occluder_scene.h"

#include <Eigen/Geometry>
#include <embree3/rtcore.h>
#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <map>

namespace mocap::carve {

CarveOptions CarveOptions::from_config(const Config& t) {
  CarveOptions o;
  o.tolerance = int(t.get_in_range("tolerance", std::int64_t(0), 0, 15));
  o.min_views = int(t.get_in_range("min_views", std::int64_t(2), 1, 16));
  o.init_tolerance = int(t.get_in_range("init_tolerance", std::int64_t(-1), -1, 15));
  return o;
}

void CarveOptions::validate(int cameras) const {
  if (cameras < 1) throw Error("carve: no cameras");
  if (cameras > 31) throw Error(fmt::format("carve: {} cameras; at most 31 are supported", cameras));
  if (tolerance < 0 || tolerance >= cameras)
    throw Error(fmt::format("carve: tolerance {} must lie in [0, {}] for {} cameras", tolerance, cameras - 1, cameras));
  if (min_views < 1 || min_views > cameras)
    throw Error(fmt::format("carve: min_views {} must lie in [1, {}] for {} cameras", min_views, cameras, cameras));
}

namespace {

constexpr unsigned kCone = 0, kFrustum = 1, kShadow = 2;
constexpr double kFar = 100.0;      // metres: static cones end far beyond any capture volume
constexpr double kMinDepth = 0.05;  // metres: parts of a column nearer the camera plane are not seen

struct Hit {
  float t;
  unsigned geom;
  float facing;  // normal . ray direction: its sign tells entering from leaving a solid
};

struct HitContext {
  RTCIntersectContext ctx;  // first member: Embree passes a pointer to it to the filter
  Hit* hits;
  int n;
  int cap;
};

void collect_hit(const RTCFilterFunctionNArguments* args) {
  auto* c = reinterpret_cast<HitContext*>(args->context);
  if (c->n < c->cap) {
    const float facing = RTCHitN_Ng_x(args->hit, args->N, 0) * RTCRayN_dir_x(args->ray, args->N, 0) +
                         RTCHitN_Ng_y(args->hit, args->N, 0) * RTCRayN_dir_y(args->ray, args->N, 0) +
                         RTCHitN_Ng_z(args->hit, args->N, 0) * RTCRayN_dir_z(args->ray, args->N, 0);
    c->hits[c->n++] = {RTCRayN_tfar(args->ray, args->N, 0), RTCHitN_geomID(args->hit, args->N, 0), facing};
  } else {
    c->n = c->cap + 1;  // overflow, reported by the caller
  }
  args->valid[0] = 0;  // reject, so that traversal goes on to every crossing
}

void check_device(RTCDevice, const char* what) { embree_check("carve", what); }

RTCGeometry triangle_geometry(RTCDevice device, const std::vector<Eigen::Vector3f>& v,
                              const std::vector<std::array<unsigned, 3>>& tris) {
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                         3 * sizeof(float), std::max<std::size_t>(v.size(), 1)));
  auto* ib = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), tris.size()));
  if (!vb || !ib) {
    rtcReleaseGeometry(g);
    check_device(device, "allocating geometry");
    throw Error("carve: Embree could not allocate geometry");
  }
  for (std::size_t i = 0; i < v.size(); ++i) {
    vb[3 * i] = v[i].x();
    vb[3 * i + 1] = v[i].y();
    vb[3 * i + 2] = v[i].z();
  }
  for (std::size_t i = 0; i < tris.size(); ++i)
    for (int k = 0; k < 3; ++k) ib[3 * i + std::size_t(k)] = tris[i][std::size_t(k)];
  rtcSetGeometryIntersectFilterFunction(g, collect_hit);
  rtcCommitGeometry(g);
  return g;
}

// Polygons as rays: each vertex's normalised image coordinates (x/z, y/z of its ray in the
// camera frame, distortion undone) and the world direction.
struct RayPolygons {
  std::vector<std::vector<Eigen::Vector2d>> normalised;
  std::vector<std::vector<Eigen::Vector3d>> directions;
};

RayPolygons to_rays(const Camera& cam, const std::vector<std::vector<cv::Point2d>>& polygons) {
  RayPolygons r;
  for (const auto& poly : polygons) {
    std::vector<Eigen::Vector2d> n;
    std::vector<Eigen::Vector3d> d;
    for (const auto& p : poly) {
      const Eigen::Vector3d w = cam.pixel_ray({p.x, p.y}).direction;
      const Eigen::Vector3d c = cam.R * w;
      n.emplace_back(c.x() / c.z(), c.y() / c.z());
      d.push_back(w);
    }
    r.normalised.push_back(std::move(n));
    r.directions.push_back(std::move(d));
  }
  return r;
}

// The cone through the polygons in world space: for each edge, the wedge between its two
// rays from distance t0 to t1 (in `pieces`); with t0 = 0 the wedges meet at the camera centre.
void add_cone(const Eigen::Vector3d& C, const RayPolygons& rp, double t0, double t1, int pieces,
              std::vector<Eigen::Vector3f>& v, std::vector<std::array<unsigned, 3>>& tris) {
  for (const auto& dirs : rp.directions) {
    const unsigned n = unsigned(dirs.size());
    const unsigned base = unsigned(v.size());
    for (const auto& d : dirs)
      for (int k = 0; k <= pieces; ++k) v.push_back((C + (t0 + (t1 - t0) * k / pieces) * d).cast<float>());
    const unsigned stride = unsigned(pieces + 1);
    for (unsigned i = 0; i < n; ++i) {
      const unsigned a = base + i * stride, b = base + ((i + 1) % n) * stride;
      for (unsigned k = 0; k < unsigned(pieces); ++k) {
        tris.push_back({a + k, b + k, b + k + 1});
        tris.push_back({a + k, b + k + 1, a + k + 1});
      }
    }
  }
}

// The same cone in the camera's projective space (u, v, w) = (X/Z, Y/Z, 1/Z): a prism, the
// polygons extruded along w over [w0, w1]. Its walls are axis-aligned extrusions, so Embree's
// boxes are tight, and lines stay lines, so a voxel column is still one ray.
void add_prism(const std::vector<std::vector<Eigen::Vector2d>>& polys, double w0, double w1,
               std::vector<Eigen::Vector3f>& v, std::vector<std::array<unsigned, 3>>& tris) {
  for (const auto& poly : polys) {
    const unsigned n = unsigned(poly.size()), base = unsigned(v.size());
    for (const auto& q : poly) {
      v.emplace_back(float(q.x()), float(q.y()), float(w0));
      v.emplace_back(float(q.x()), float(q.y()), float(w1));
    }
    for (unsigned i = 0; i < n; ++i) {
      const unsigned a = base + 2 * i, b = base + 2 * ((i + 1) % n);
      tris.push_back({a, b, b + 1});
      tris.push_back({a, b + 1, a + 1});
    }
  }
}

std::vector<cv::Point2d> image_border(const Camera& cam) {
  std::vector<cv::Point2d> b;
  const double W = cam.width - 0.5, H = cam.height - 0.5;
  const int steps = 16;  // the border is curved in ray space when the lens distorts
  for (int i = 0; i < steps; ++i) b.emplace_back(-0.5 + (W + 0.5) * i / steps, -0.5);
  for (int i = 0; i < steps; ++i) b.emplace_back(W, -0.5 + (H + 0.5) * i / steps);
  for (int i = 0; i < steps; ++i) b.emplace_back(W - (W + 0.5) * i / steps, H);
  for (int i = 0; i < steps; ++i) b.emplace_back(-0.5, H - (H + 0.5) * i / steps);
  return b;
}

// The shadow volume of closed meshes seen from C: camera-facing triangles plus the extruded
// silhouette edges. A point is inside iff the segment from C to it meets a mesh.
void add_shadow_volumes(const Eigen::Vector3d& C, const std::vector<Mesh>& meshes, std::vector<Eigen::Vector3f>& v,
                        std::vector<std::array<unsigned, 3>>& tris) {
  for (const Mesh& m : meshes) {
    const unsigned base = unsigned(v.size());
    for (const auto& p : m.vertices) v.push_back(p.cast<float>());
    const unsigned far_base = unsigned(v.size());
    for (const auto& p : m.vertices) v.push_back((p + kFar * (p - C).normalized()).cast<float>());
    std::vector<char> front(m.triangles.size());
    std::map<std::pair<int, int>, std::size_t> edge_owner;
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
      const auto& tri = m.triangles[t];
      const Eigen::Vector3d a = m.vertices[std::size_t(tri[0])], b = m.vertices[std::size_t(tri[1])],
                            c = m.vertices[std::size_t(tri[2])];
      front[t] = (b - a).cross(c - a).dot(C - a) > 0;
      if (front[t]) tris.push_back({base + unsigned(tri[0]), base + unsigned(tri[1]), base + unsigned(tri[2])});
      for (int k = 0; k < 3; ++k) edge_owner[{tri[std::size_t(k)], tri[std::size_t((k + 1) % 3)]}] = t;
    }
    for (const auto& [e, t] : edge_owner) {
      const auto twin = edge_owner.find({e.second, e.first});
      if (twin == edge_owner.end() || !front[t] || front[twin->second]) continue;  // silhouette: front | back
      const unsigned a = base + unsigned(e.first), b = base + unsigned(e.second);
      const unsigned fa = far_base + unsigned(e.first), fb = far_base + unsigned(e.second);
      tris.push_back({a, b, fb});
      tris.push_back({a, fb, fa});
    }
  }
}

// Even-odd point-in-polygons in normalised image coordinates, with edges bucketed by y: the
// same straight edges as the cones' faces, so a point's status agrees with the cone.
class PolygonTest {
 public:
  void build(const std::vector<std::vector<Eigen::Vector2d>>& polys) {
    edges_.clear();
    for (const auto& p : polys)
      for (std::size_t i = 0; i < p.size(); ++i) edges_.push_back({p[i], p[(i + 1) % p.size()]});
    y0_ = 1e300;
    double y1 = -1e300;
    for (const auto& e : edges_) {
      y0_ = std::min({y0_, e.a.y(), e.b.y()});
      y1 = std::max({y1, e.a.y(), e.b.y()});
    }
    const int nb = edges_.empty() ? 1 : std::max(1, std::min(4096, int(edges_.size())));
    inv_h_ = edges_.empty() || y1 <= y0_ ? 0.0 : nb / (y1 - y0_);
    buckets_.assign(std::size_t(nb), {});
    for (std::size_t i = 0; i < edges_.size(); ++i) {
      const auto& e = edges_[i];
      const int b0 = bucket(std::min(e.a.y(), e.b.y())), b1 = bucket(std::max(e.a.y(), e.b.y()));
      for (int b = b0; b <= b1; ++b) buckets_[std::size_t(b)].push_back(unsigned(i));
    }
  }
  bool inside(const Eigen::Vector2d& p) const {
    if (edges_.empty()) return false;
    bool in = false;
    for (const unsigned i : buckets_[std::size_t(bucket(p.y()))]) {
      const Eigen::Vector2d& a = edges_[i].a;
      const Eigen::Vector2d& b = edges_[i].b;
      if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y()))
        in = !in;
    }
    return in;
  }

 private:
  struct Edge {
    Eigen::Vector2d a, b;
  };
  int bucket(double y) const { return std::clamp(int((y - y0_) * inv_h_), 0, int(buckets_.size()) - 1); }
  std::vector<Edge> edges_;
  std::vector<std::vector<unsigned>> buckets_;
  double y0_ = 0, inv_h_ = 0;
};

struct CameraState {
  Camera cam;
  Eigen::Vector3d centre;
  double w_lo = 0, w_hi = 0;        // 1/Z over the padded volume (Z clipped at kMinDepth)
  std::vector<std::uint64_t> seen;  // static: per column, the z bits this camera sees (in view, not hidden)
  // Per frame:
  bool used = false;
  RTCScene scene = nullptr;
  PolygonTest polygons;
  Eigen::AlignedBox2d sil_box;  // the silhouette's box in normalised image coordinates

  // Can the column through (x, y) meet the silhouette cone at all? Its image is a straight
  // segment in normalised coordinates: compare boxes (conservative).
  bool may_meet(const Eigen::Vector2d& xy, double z0, double z1) const {
    if (sil_box.isEmpty()) return false;
    const Eigen::Vector3d a = cam.to_camera({xy.x(), xy.y(), z0}), b = cam.to_camera({xy.x(), xy.y(), z1});
    if (a.z() <= 1e-9 || b.z() <= 1e-9) return true;  // the column passes beside or behind the camera
    const Eigen::Vector2d pa(a.x() / a.z(), a.y() / a.z()), pb(b.x() / b.z(), b.y() / b.z());
    const Eigen::AlignedBox2d seg(pa.cwiseMin(pb), pa.cwiseMax(pb));
    return seg.intersects(sil_box);
  }
};

struct Scratch {
  std::vector<Hit> hits = std::vector<Hit>(4096);
  std::vector<std::uint64_t> planes_against, planes_seeing, fg, against;
};

// Sets the bits of voxel centres with z in (za, zb) in `row`.
void set_z_range(std::uint64_t* row, const VoxelGrid& g, double za, double zb) {
  const double f0 = (za - g.origin().z()) / g.voxel_size() - 0.5, f1 = (zb - g.origin().z()) / g.voxel_size() - 0.5;
  const int k0 = std::max(0, int(std::floor(f0)) + 1), k1 = std::min(g.nz() - 1, int(std::ceil(f1)) - 1);
  if (k0 > k1) return;
  for (int w = k0 >> 6; w <= (k1 >> 6); ++w) {
    const int lo = w == (k0 >> 6) ? (k0 & 63) : 0, hi = w == (k1 >> 6) ? (k1 & 63) : 63;
    row[w] |= bit_range(lo, hi);
  }
}

// Adds bit vector x into a bit-sliced counter (planes[p * wpr + w] is bit p of the count).
void add_to_counter(std::uint64_t* planes, int nplanes, int wpr, const std::uint64_t* x) {
  for (int w = 0; w < wpr; ++w) {
    std::uint64_t carry = x[w];
    for (int p = 0; p < nplanes && carry; ++p) {
      std::uint64_t& plane = planes[p * wpr + w];
      const std::uint64_t next = plane & carry;
      plane ^= carry;
      carry = next;
    }
  }
}

// Bits where the counter exceeds k.
std::uint64_t counter_greater(const std::uint64_t* planes, int nplanes, int wpr, int w, int k) {
  std::uint64_t gt = 0, eq = ~std::uint64_t(0);
  for (int p = nplanes - 1; p >= 0; --p) {
    const std::uint64_t plane = planes[p * wpr + w];
    if ((k >> p) & 1) eq &= plane;
    else {
      gt |= eq & plane;
      eq &= ~plane;
    }
  }
  return gt;
}

// Casts the segment from `from` to `to` (ray parameter 0..1) against `scene`, returning the
// sorted crossings, each surface crossing in one sense counted once (two triangles sharing an
// edge may both report it); a graze (in and out) stays two crossings.
int cast_segment(RTCScene scene, Scratch& s, const Eigen::Vector3d& from, const Eigen::Vector3d& to, const char* who) {
  HitContext ctx;
  rtcInitIntersectContext(&ctx.ctx);
  ctx.hits = s.hits.data();
  ctx.n = 0;
  ctx.cap = int(s.hits.size());
  RTCRayHit rh{};
  const Eigen::Vector3d d = to - from;
  rh.ray.org_x = float(from.x());
  rh.ray.org_y = float(from.y());
  rh.ray.org_z = float(from.z());
  rh.ray.dir_x = float(d.x());
  rh.ray.dir_y = float(d.y());
  rh.ray.dir_z = float(d.z());
  rh.ray.tnear = 0;
  rh.ray.tfar = 1.0f;
  rh.ray.mask = ~0u;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene, &ctx.ctx, &rh);
  if (ctx.n > ctx.cap)
    throw Error(fmt::format("carve: camera {}: more than {} surface crossings on one column", who, ctx.cap));
  Hit* h = ctx.hits;
  std::sort(h, h + ctx.n, [](const Hit& a, const Hit& b) { return a.t < b.t || (a.t == b.t && a.geom < b.geom); });
  int n = 0;
  for (int i = 0; i < ctx.n; ++i) {
    bool dup = false;
    for (int j = n - 1; j >= 0 && h[i].t - h[j].t <= 1e-6f; --j)
      if (h[j].geom == h[i].geom && (h[j].facing > 0) == (h[i].facing > 0)) dup = true;
    if (!dup) h[n++] = h[i];
  }
  return n;
}

}  // namespace

struct SilhouetteCarver::Impl {
  CarveOptions options;
  VoxelGrid volume;
  std::vector<CameraState> cams;
  std::vector<Camera> camera_list;
  std::vector<std::string> notes;
  RTCDevice device = nullptr;
  RTCGeometry empty = nullptr;
  tbb::task_arena arena;
  tbb::enumerable_thread_specific<Scratch> scratch;
  int nplanes = 1;
  double z_top = 0, z_bottom = 0;  // the padded slab the frame cones cover

  explicit Impl(int threads) : arena(threads > 0 ? threads : tbb::info::default_concurrency()) {}
  ~Impl() {
    for (auto& c : cams)
      if (c.scene) rtcReleaseScene(c.scene);
  }

  // What camera c sees of each column (static): from a start where it sees nothing, the
  // crossings of its field-of-view cone and of the occluders' shadow volumes.
  void compute_seen(CameraState& c, const std::vector<Mesh>& occluders) {
    const VoxelGrid& g = volume;
    const int wpr = g.words_per_row();
    std::vector<Eigen::Vector3f> v;
    std::vector<std::array<unsigned, 3>> t;
    add_cone(c.centre, to_rays(c.cam, {image_border(c.cam)}), 0.0, kFar, 1, v, t);
    RTCScene scene = rtcNewScene(device);
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    RTCGeometry fg = triangle_geometry(device, v, t);
    rtcAttachGeometryByID(scene, fg, kFrustum);
    rtcReleaseGeometry(fg);
    if (!occluders.empty()) {
      v.clear();
      t.clear();
      add_shadow_volumes(c.centre, occluders, v, t);
      RTCGeometry sg = triangle_geometry(device, v, t);
      rtcAttachGeometryByID(scene, sg, kShadow);
      rtcReleaseGeometry(sg);
    }
    const OccluderScene occ(occluders);
    rtcCommitScene(scene);
    check_device(device, "building a camera's field of view");
    // Start where the camera sees nothing: far above (behind it or out of its image), else far below.
    const Camera& cam = c.cam;
    auto outside = [&](const Eigen::Vector3d& p) {
      if (cam.to_camera(p).z() <= 0) return true;
      const Eigen::Vector2d px = cam.project(p);
      return !std::isfinite(px.x()) || px.x() < -cam.width || px.x() > 2.0 * cam.width || px.y() < -cam.height ||
             px.y() > 2.0 * cam.height;
    };
    const double up = g.max_corner().z() + 50.0, down = g.origin().z() - 50.0;
    bool ok_up = true, ok_down = true;
    for (int corner = 0; corner < 5; ++corner) {
      const Eigen::Vector3d mid = (g.origin() + g.max_corner()) / 2;
      const double x = corner == 4 ? mid.x() : corner & 1 ? g.max_corner().x() : g.origin().x();
      const double y = corner == 4 ? mid.y() : corner & 2 ? g.max_corner().y() : g.origin().y();
      ok_up = ok_up && outside({x, y, up});
      ok_down = ok_down && outside({x, y, down});
    }
    if (!ok_up && !ok_down) {
      rtcReleaseScene(scene);
      throw Error(
          fmt::format("camera {}: sees the whole vertical extent above and below the volume; "
                      "column carving needs one end out of view",
                      cam.name));
    }
    const double start = ok_up ? up : down, stop = ok_up ? g.origin().z() - 1.0 : g.max_corner().z() + 1.0;
    c.seen.assign(std::size_t(g.nx()) * std::size_t(g.ny()) * std::size_t(wpr), 0);
    arena.execute([&] {
      tbb::parallel_for(0, g.ny(), [&](int iy) {
        Scratch& s = scratch.local();
        for (int ix = 0; ix < g.nx(); ++ix) {
          const Eigen::Vector3d base = g.centre(ix, iy, 0);
          // Whether the start is hidden, so that crossing the shadow volumes toggles from there.
          bool hidden = occ.blocked({base.x(), base.y(), start}, c.centre);
          const int n =
              cast_segment(scene, s, {base.x(), base.y(), start}, {base.x(), base.y(), stop}, cam.name.c_str());
          std::uint64_t* row = c.seen.data() + g.row_offset(ix, iy);
          bool in_view = false;
          double z_prev = start;
          for (int i = 0; i <= n; ++i) {
            const double z = i < n ? start + (stop - start) * double(s.hits[std::size_t(i)].t) : stop;
            if (in_view && !hidden) set_z_range(row, g, std::min(z_prev, z), std::max(z_prev, z));
            z_prev = z;
            if (i < n) {
              if (s.hits[std::size_t(i)].geom == kFrustum) in_view = !in_view;
              else hidden = !hidden;
            }
          }
          // A camera never sees a voxel behind it (the cone is one-sided; this guards rounding).
          for (int k = 0; k < g.nz(); ++k)
            if (cam.to_camera(g.centre(ix, iy, k)).z() <= 0) row[k >> 6] &= ~(std::uint64_t(1) << (k & 63));
        }
      });
    });
    rtcReleaseScene(scene);
  }
};

SilhouetteCarver::SilhouetteCarver(std::vector<Camera> cameras, const VoxelGrid& volume, std::vector<Mesh> occluders,
                                   CarveOptions options)
    : impl_(std::make_unique<Impl>(options.threads)) {
  options.validate(int(cameras.size()));
  Impl& I = *impl_;
  I.options = options;
  I.volume = VoxelGrid(volume.origin(), volume.voxel_size(), volume.dims());
  while ((1 << I.nplanes) <= int(cameras.size())) ++I.nplanes;
  I.device = embree_device();
  for (const auto& m : occluders) check_closed(m, "occluder '" + m.name + "'");
  const VoxelGrid& g = I.volume;
  const double pad = 2 * g.voxel_size();
  I.z_bottom = g.origin().z() - pad;
  I.z_top = g.max_corner().z() + pad;
  const Eigen::Vector3d lo = g.origin() - Eigen::Vector3d::Constant(pad),
                        hi = g.max_corner() + Eigen::Vector3d::Constant(pad);
  for (auto& cam : cameras) {
    cam.validate(fmt::format("camera {}", cam.name));
    if (cam.width <= 0 || cam.height <= 0) throw Error(fmt::format("camera {}: image size unknown", cam.name));
    CameraState c;
    c.cam = cam;
    c.centre = cam.centre();
    // The depth range of the padded volume in this camera (a box's extremes are at corners).
    double zmin = 1e300, zmax = -1e300;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d corner(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z());
      const double z = cam.to_camera(corner).z();
      zmin = std::min(zmin, z);
      zmax = std::max(zmax, z);
    }
    zmin = std::max(zmin, kMinDepth);
    zmax = std::max(zmax, 2 * kMinDepth);
    c.w_lo = 1.0 / zmax * (1 - 1e-6);
    c.w_hi = 1.0 / zmin * (1 + 1e-6);
    I.compute_seen(c, occluders);
    if (std::all_of(c.seen.begin(), c.seen.end(), [](std::uint64_t w) { return w == 0; }))
      I.notes.push_back(
          fmt::format("camera {}: sees none of the volume (behind it, or looking away); it takes no part", cam.name));
    I.camera_list.push_back(cam);
    I.cams.push_back(std::move(c));
  }
}

SilhouetteCarver::~SilhouetteCarver() = default;

const std::vector<Camera>& SilhouetteCarver::cameras() const { return impl_->camera_list; }
const CarveOptions& SilhouetteCarver::options() const { return impl_->options; }
const std::vector<std::string>& SilhouetteCarver::notes() const { return impl_->notes; }

CarveReport SilhouetteCarver::carve(const std::vector<cv::Mat>& masks, VoxelGrid& out) {
  Impl& I = *impl_;
  const VoxelGrid& g = I.volume;
  if (masks.size() != I.cams.size())
    throw Error(fmt::format("carve: {} masks for {} cameras", masks.size(), I.cams.size()));
  CarveReport report;
  for (std::size_t i = 0; i < I.cams.size(); ++i) {
    const cv::Mat& m = masks[i];
    const Camera& cam = I.cams[i].cam;
    if (!m.empty() && (m.cols != cam.width || m.rows != cam.height))
      throw Error(fmt::format("camera {}: mask is {}x{} but the calibration says {}x{}", cam.name, m.cols, m.rows,
                              cam.width, cam.height));
    if (!m.empty() && m.type() != CV_8UC1)
      throw Error(fmt::format("camera {}: mask must be 8-bit, one channel", cam.name));
  }
  // Per camera: the silhouette's cone over the padded slab, and its xy box there.
  std::vector<std::string> notes(I.cams.size());
  I.arena.execute([&] {
    tbb::parallel_for(std::size_t(0), I.cams.size(), [&](std::size_t i) {
      CameraState& c = I.cams[i];
      if (c.scene) rtcReleaseScene(c.scene);
      c.scene = nullptr;
      c.used = false;
      if (masks[i].empty()) {
        notes[i] = fmt::format("camera {}: no image this frame; carving from the others", c.cam.name);
        return;
      }
      const RayPolygons rp = to_rays(c.cam, silhouette_polygons(masks[i]));
      if (rp.directions.empty()) notes[i] = fmt::format("camera {}: empty mask (no foreground)", c.cam.name);
      c.polygons.build(rp.normalised);
      c.sil_box.setEmpty();
      for (const auto& poly : rp.normalised)
        for (const auto& q : poly) c.sil_box.extend(q);
      std::vector<Eigen::Vector3f> v;
      std::vector<std::array<unsigned, 3>> t;
      add_prism(rp.normalised, c.w_lo, c.w_hi, v, t);
      c.scene = rtcNewScene(I.device);
      rtcSetSceneFlags(c.scene, RTC_SCENE_FLAG_ROBUST);
      if (!t.empty()) {
        RTCGeometry cone = triangle_geometry(I.device, v, t);
        rtcAttachGeometryByID(c.scene, cone, kCone);
        rtcReleaseGeometry(cone);
      }
      rtcCommitScene(c.scene);
      c.used = true;
    });
  });
  check_device(I.device, "building a frame's silhouette cones");
  for (std::size_t i = 0; i < I.cams.size(); ++i) {
    if (!notes[i].empty()) report.warnings.push_back(notes[i]);
    report.cameras_used += I.cams[i].used;
  }
  if (report.cameras_used < I.options.min_views)
    throw Error(fmt::format("carve: only {} camera(s) have an image this frame; at least {} must see a voxel",
                            report.cameras_used, I.options.min_views));
  out = VoxelGrid(g.origin(), g.voxel_size(), g.dims());
  const int wpr = g.words_per_row(), nplanes = I.nplanes, k = I.options.tolerance, m = I.options.min_views;
  std::atomic<std::int64_t> cast{0};
  auto work = [&](const tbb::blocked_range<int>& r) {
    Scratch& s = I.scratch.local();
    s.planes_against.resize(std::size_t(nplanes * wpr));
    s.planes_seeing.resize(std::size_t(nplanes * wpr));
    s.fg.resize(std::size_t(wpr));
    s.against.resize(std::size_t(wpr));
    std::int64_t local_cast = 0;
    for (int iy = r.begin(); iy != r.end(); ++iy)
      for (int ix = 0; ix < g.nx(); ++ix) {
        const std::size_t off = g.row_offset(ix, iy);
        const Eigen::Vector2d xy = g.centre(ix, iy, 0).head<2>();
        // First with what is known without rays: cameras whose silhouette the column cannot
        // meet see background wherever they see it. If no voxel can survive that, skip.
        std::fill(s.planes_against.begin(), s.planes_against.end(), 0);
        std::fill(s.planes_seeing.begin(), s.planes_seeing.end(), 0);
        bool any_open = false;
        for (const auto& c : I.cams) {
          if (!c.used) continue;
          const std::uint64_t* seen = c.seen.data() + off;
          add_to_counter(s.planes_seeing.data(), nplanes, wpr, seen);
          if (!c.may_meet(xy, I.z_bottom, I.z_top)) add_to_counter(s.planes_against.data(), nplanes, wpr, seen);
          else any_open = true;
        }
        std::uint64_t possible = 0;
        for (int w = 0; w < wpr; ++w)
          possible |= ~counter_greater(s.planes_against.data(), nplanes, wpr, w, k) &
                      counter_greater(s.planes_seeing.data(), nplanes, wpr, w, m - 1);
        std::uint64_t* row = out.row(ix, iy);
        if (!possible || !any_open) continue;  // the row stays empty
        ++local_cast;
        for (const auto& c : I.cams) {
          if (!c.used || !c.may_meet(xy, I.z_bottom, I.z_top)) continue;
          // The silhouette's bits along the column, cast in the camera's projective space:
          // the column's ends there, its start status from the polygons themselves, then a
          // toggle at each crossing of the prism's walls.
          std::fill(s.fg.begin(), s.fg.end(), 0);
          Eigen::Vector3d A = c.cam.to_camera({xy.x(), xy.y(), I.z_top}),
                          B = c.cam.to_camera({xy.x(), xy.y(), I.z_bottom});
          double za = I.z_top, zb = I.z_bottom;
          const bool in_front = A.z() >= kMinDepth || B.z() >= kMinDepth;
          if (in_front && (A.z() < kMinDepth || B.z() < kMinDepth)) {  // clip to the seen side of the camera
            const double f = (kMinDepth - A.z()) / (B.z() - A.z());
            const Eigen::Vector3d P = A + f * (B - A);
            const double zp = za + f * (zb - za);
            if (A.z() < kMinDepth) {
              A = P;
              za = zp;
            } else {
              B = P;
              zb = zp;
            }
          }
          const Eigen::Vector3d Pa(A.x() / A.z(), A.y() / A.z(), 1 / A.z()),
              Pb(B.x() / B.z(), B.y() / B.z(), 1 / B.z());
          bool in_sil = in_front && c.polygons.inside(Pa.head<2>());
          const int n = in_front ? cast_segment(c.scene, s, Pa, Pb, c.cam.name.c_str()) : 0;
          double z_prev = za;
          for (int i = 0; i <= n; ++i) {
            double z = zb;
            if (i < n) {  // back from w = 1/Z on the projective segment to the world column
              const double w = Pa.z() + double(s.hits[std::size_t(i)].t) * (Pb.z() - Pa.z());
              const double f = (1.0 / w - A.z()) / (B.z() - A.z());
              z = za + f * (zb - za);
            }
            if (in_sil) set_z_range(s.fg.data(), g, std::min(z, z_prev), std::max(z, z_prev));
            z_prev = z;
            in_sil = !in_sil;
          }
          const std::uint64_t* seen = c.seen.data() + off;
          for (int w = 0; w < wpr; ++w) s.against[std::size_t(w)] = seen[w] & ~s.fg[std::size_t(w)];
          add_to_counter(s.planes_against.data(), nplanes, wpr, s.against.data());
        }
        for (int w = 0; w < wpr; ++w)
          row[w] = ~counter_greater(s.planes_against.data(), nplanes, wpr, w, k) &
                   counter_greater(s.planes_seeing.data(), nplanes, wpr, w, m - 1);
      }
    cast += local_cast;
  };
  I.arena.execute([&] { tbb::parallel_for(tbb::blocked_range<int>(0, g.ny(), 2), work); });
  report.columns_cast = cast.load();
  return report;
}

}  // namespace mocap::carve
