#include "mocap/carve/carver.h"

#include "mocap/config.h"
#include "mocap/error.h"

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
#include <bit>
#include <cmath>
#include <limits>
#include <map>

namespace mocap::carve {

CarveOptions CarveOptions::from_config(const Config& t) {
  CarveOptions o;
  o.tolerance = int(t.get_in_range("tolerance", std::int64_t(0), 0, 15));
  o.min_views = int(t.get_in_range("min_views", std::int64_t(2), 1, 16));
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
constexpr double kFar = 100.0;  // metres: cones end far beyond any capture volume

struct Hit {
  float t;
  unsigned geom;
  float facing;  // z of the surface normal: the sign tells entering from leaving a cone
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
    c->hits[c->n++] = {RTCRayN_tfar(args->ray, args->N, 0), RTCHitN_geomID(args->hit, args->N, 0),
                       RTCHitN_Ng_z(args->hit, args->N, 0)};
  } else {
    c->n = c->cap + 1;  // overflow, reported by the caller
  }
  args->valid[0] = 0;  // reject, so that traversal goes on to every crossing
}

void check_device(RTCDevice device, const char* what) {
  const RTCError e = rtcGetDeviceError(device);
  if (e != RTC_ERROR_NONE) throw Error(fmt::format("carve: Embree failed while {} (error {})", what, int(e)));
}

RTCGeometry triangle_geometry(RTCDevice device, const std::vector<Eigen::Vector3f>& v,
                              const std::vector<std::array<unsigned, 3>>& tris) {
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), std::max<std::size_t>(v.size(), 1)));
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

// A fan of triangles from the camera centre through each polygon's rays: the polygons' cone.
void add_cones(const Camera& cam, const std::vector<std::vector<cv::Point2d>>& polygons, std::vector<Eigen::Vector3f>& v,
               std::vector<std::array<unsigned, 3>>& tris, Eigen::AlignedBox2d* xy_box = nullptr, double z0 = 0,
               double z1 = 0) {
  const Eigen::Vector3d C = cam.centre();
  const unsigned apex = unsigned(v.size());
  v.push_back(C.cast<float>());
  for (const auto& poly : polygons) {
    const unsigned first = unsigned(v.size());
    for (const auto& p : poly) {
      const Ray r = cam.pixel_ray({p.x, p.y});
      v.push_back((C + kFar * r.direction).cast<float>());
      if (xy_box) {
        // Where this generator crosses the volume's bottom and top planes (the section of the
        // cone inside the slab lies in the box of these points, if all cross in front).
        for (const double z : {z0, z1}) {
          const double t = std::abs(r.direction.z()) > 1e-12 ? (z - C.z()) / r.direction.z() : -1.0;
          if (t > 0) {
            xy_box->extend((C + t * r.direction).head<2>());
          } else {
            xy_box->extend(Eigen::Vector2d::Constant(-1e30));
            xy_box->extend(Eigen::Vector2d::Constant(1e30));
          }
        }
      }
    }
    const unsigned n = unsigned(poly.size());
    for (unsigned i = 0; i < n; ++i) tris.push_back({apex, first + i, first + (i + 1) % n});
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

struct CameraState {
  Camera cam;
  Eigen::Vector3d centre;
  double dir = -1;    // column rays run downwards (-1) or upwards (+1) for this camera
  double start = 0;   // z of the rays' start, outside everything this camera can see
  RTCGeometry frustum = nullptr;
  RTCGeometry shadow = nullptr;  // null without occluders
  RTCScene occluders = nullptr;  // the occluders alone, for start-point tests
  std::vector<char> fully_seen;  // per column (iy * nx + ix): in view end to end, never hidden
  // Per frame:
  RTCScene scene = nullptr;
  RTCGeometry cone = nullptr;
  bool used = false;
  Eigen::AlignedBox2d sil_box;  // xy box of the silhouette cone within the volume's slab
};

struct Scratch {
  std::vector<Hit> hits = std::vector<Hit>(4096);
  std::vector<std::uint64_t> planes_against, planes_seeing, seeing, fg;
};

// Sets the bits of voxel centres with z in (za, zb) in `row`.
void set_z_range(std::uint64_t* row, const VoxelGrid& g, double za, double zb) {
  const double f0 = (za - g.origin().z()) / g.voxel_size() - 0.5, f1 = (zb - g.origin().z()) / g.voxel_size() - 0.5;
  const int k0 = std::max(0, int(std::floor(f0)) + 1), k1 = std::min(g.nz() - 1, int(std::ceil(f1)) - 1);
  for (int k = k0; k <= k1; ++k) row[k >> 6] |= std::uint64_t(1) << (k & 63);
}

// Adds bit vector x into a bit-sliced counter (planes[p][w] is bit p of the count).
void add_to_counter(std::vector<std::uint64_t>& planes, int nplanes, int wpr, const std::uint64_t* x) {
  for (int w = 0; w < wpr; ++w) {
    std::uint64_t carry = x[w];
    for (int p = 0; p < nplanes && carry; ++p) {
      std::uint64_t& plane = planes[std::size_t(p * wpr + w)];
      const std::uint64_t next = plane & carry;
      plane ^= carry;
      carry = next;
    }
  }
}

// Bits where the counter exceeds k.
std::uint64_t counter_greater(const std::vector<std::uint64_t>& planes, int nplanes, int wpr, int w, int k) {
  std::uint64_t gt = 0, eq = ~std::uint64_t(0);
  for (int p = nplanes - 1; p >= 0; --p) {
    const std::uint64_t plane = planes[std::size_t(p * wpr + w)];
    if ((k >> p) & 1) eq &= plane;
    else {
      gt |= eq & plane;
      eq &= ~plane;
    }
  }
  return gt;
}

}  // namespace

struct SilhouetteCarver::Impl {
  CarveOptions options;
  VoxelGrid volume;
  std::vector<CameraState> cams;
  std::vector<Camera> camera_list;
  std::vector<Mesh> occluders;
  RTCDevice device = nullptr;
  tbb::task_arena arena;
  tbb::enumerable_thread_specific<Scratch> scratch;
  int nplanes = 1;

  explicit Impl(int threads) : arena(threads > 0 ? threads : tbb::info::default_concurrency()) {}
  ~Impl() {
    for (auto& c : cams) {
      if (c.scene) rtcReleaseScene(c.scene);
      if (c.cone) rtcReleaseGeometry(c.cone);
      if (c.frustum) rtcReleaseGeometry(c.frustum);
      if (c.shadow) rtcReleaseGeometry(c.shadow);
      if (c.occluders) rtcReleaseScene(c.occluders);
    }
    if (device) rtcReleaseDevice(device);
  }

  // Casts the column (ix, iy) for camera c; fills seeing/fg bits (wpr words each).
  void cast_column(const CameraState& c, Scratch& s, int ix, int iy, std::uint64_t* seeing, std::uint64_t* fg) const {
    const VoxelGrid& g = volume;
    const int wpr = g.words_per_row();
    std::fill(seeing, seeing + wpr, 0);
    std::fill(fg, fg + wpr, 0);
    const Eigen::Vector3d base = g.centre(ix, iy, 0);
    const double zlo = g.origin().z(), zhi = g.max_corner().z();
    bool hidden = false;
    if (c.occluders) {
      RTCIntersectContext octx;
      rtcInitIntersectContext(&octx);
      RTCRay ray{};
      const Eigen::Vector3d o(base.x(), base.y(), c.start);
      const Eigen::Vector3d d = c.centre - o;
      ray.org_x = float(o.x());
      ray.org_y = float(o.y());
      ray.org_z = float(o.z());
      ray.dir_x = float(d.x());
      ray.dir_y = float(d.y());
      ray.dir_z = float(d.z());
      ray.tnear = 0.0f;
      ray.tfar = 1.0f;
      ray.mask = ~0u;
      rtcOccluded1(c.occluders, &octx, &ray);
      hidden = ray.tfar < 0;
    }
    HitContext ctx;
    rtcInitIntersectContext(&ctx.ctx);
    ctx.hits = s.hits.data();
    ctx.n = 0;
    ctx.cap = int(s.hits.size());
    RTCRayHit rh{};
    rh.ray.org_x = float(base.x());
    rh.ray.org_y = float(base.y());
    rh.ray.org_z = float(c.start);
    rh.ray.dir_x = 0;
    rh.ray.dir_y = 0;
    rh.ray.dir_z = float(c.dir);
    rh.ray.tnear = 0;
    rh.ray.tfar = float(c.dir < 0 ? c.start - zlo + 1.0 : zhi - c.start + 1.0);
    rh.ray.mask = ~0u;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(c.scene, &ctx.ctx, &rh);
    if (ctx.n > ctx.cap) throw Error(fmt::format("carve: camera {}: more than {} surface crossings on one column", c.cam.name, ctx.cap));
    Hit* h = ctx.hits;
    std::sort(h, h + ctx.n, [](const Hit& a, const Hit& b) { return a.t < b.t || (a.t == b.t && a.geom < b.geom); });
    // Two triangles sharing an edge may both report the same crossing (and a filter may see a
    // hit twice): count a crossing of one surface at one point, in one sense, once. A graze
    // (in and out at the same point, opposite senses) stays two crossings.
    int n = 0;
    for (int i = 0; i < ctx.n; ++i) {
      bool dup = false;
      for (int j = n - 1; j >= 0 && h[i].t - h[j].t <= 1e-6f * std::max(1.0f, h[i].t); --j)
        if (h[j].geom == h[i].geom && (h[j].facing > 0) == (h[i].facing > 0)) dup = true;
      if (!dup) h[n++] = h[i];
    }
    bool in_view = false, in_sil = false;
    double z_prev = c.start;
    auto z_at = [&](float t) { return c.start + c.dir * double(t); };
    auto emit = [&](double za, double zb) {
      if (za > zb) std::swap(za, zb);
      if (zb < zlo || za > zhi || !in_view || hidden) return;
      std::uint64_t* rows[2] = {seeing, in_sil ? fg : nullptr};
      for (auto* r : rows)
        if (r) set_z_range(r, g, za, zb);
    };
    for (int i = 0; i < n; ++i) {
      const double z = z_at(h[i].t);
      emit(z_prev, z);
      z_prev = z;
      if (h[i].geom == kCone) in_sil = !in_sil;
      else if (h[i].geom == kFrustum) in_view = !in_view;
      else hidden = !hidden;
    }
    emit(z_prev, c.dir < 0 ? zlo - 1.0 : zhi + 1.0);
  }
};

SilhouetteCarver::SilhouetteCarver(std::vector<Camera> cameras, const VoxelGrid& volume, std::vector<Mesh> occluders,
                                   CarveOptions options)
    : impl_(std::make_unique<Impl>(options.threads)) {
  options.validate(int(cameras.size()));
  impl_->options = options;
  impl_->volume = VoxelGrid(volume.origin(), volume.voxel_size(), volume.dims());
  impl_->occluders = std::move(occluders);
  while ((1 << impl_->nplanes) <= int(cameras.size())) ++impl_->nplanes;
  impl_->device = rtcNewDevice("threads=1");
  if (!impl_->device) throw Error(fmt::format("carve: cannot create an Embree device (error {})", int(rtcGetDeviceError(nullptr))));
  for (const auto& m : impl_->occluders) check_closed(m, "occluder '" + m.name + "'");
  const VoxelGrid& g = impl_->volume;
  for (auto& cam : cameras) {
    cam.validate(fmt::format("camera {}", cam.name));
    if (cam.width <= 0 || cam.height <= 0) throw Error(fmt::format("camera {}: image size unknown", cam.name));
    CameraState c;
    c.cam = cam;
    c.centre = cam.centre();
    // Start the column rays where this camera sees nothing: behind it, or far outside its image.
    auto outside = [&](const Eigen::Vector3d& p) {
      if (cam.to_camera(p).z() <= 0) return true;
      const Eigen::Vector2d px = cam.project(p);
      return !std::isfinite(px.x()) || px.x() < -cam.width || px.x() > 2.0 * cam.width || px.y() < -cam.height ||
             px.y() > 2.0 * cam.height;
    };
    const Eigen::Vector3d mid = (g.origin() + g.max_corner()) / 2;
    const double up = g.max_corner().z() + 50.0, down = g.origin().z() - 50.0;
    bool ok_up = true, ok_down = true;
    for (int corner = 0; corner < 4; ++corner) {
      const double x = corner & 1 ? g.max_corner().x() : g.origin().x(), y = corner & 2 ? g.max_corner().y() : g.origin().y();
      ok_up = ok_up && outside({x, y, up});
      ok_down = ok_down && outside({x, y, down});
    }
    ok_up = ok_up && outside({mid.x(), mid.y(), up});
    ok_down = ok_down && outside({mid.x(), mid.y(), down});
    if (!ok_up && !ok_down)
      throw Error(fmt::format("camera {}: sees the whole vertical extent above and below the volume; "
                              "column carving needs one end out of view",
                              cam.name));
    c.dir = ok_up ? -1 : 1;
    c.start = ok_up ? up : down;
    std::vector<Eigen::Vector3f> v;
    std::vector<std::array<unsigned, 3>> t;
    add_cones(cam, {image_border(cam)}, v, t);
    c.frustum = triangle_geometry(impl_->device, v, t);
    if (!impl_->occluders.empty()) {
      v.clear();
      t.clear();
      add_shadow_volumes(c.centre, impl_->occluders, v, t);
      c.shadow = triangle_geometry(impl_->device, v, t);
      c.occluders = rtcNewScene(impl_->device);
      for (const auto& m : impl_->occluders) {
        std::vector<Eigen::Vector3f> mv;
        std::vector<std::array<unsigned, 3>> mt;
        for (const auto& p : m.vertices) mv.push_back(p.cast<float>());
        for (const auto& tri : m.triangles) mt.push_back({unsigned(tri[0]), unsigned(tri[1]), unsigned(tri[2])});
        RTCGeometry mg = triangle_geometry(impl_->device, mv, mt);
        rtcSetGeometryIntersectFilterFunction(mg, nullptr);
        rtcCommitGeometry(mg);
        rtcAttachGeometry(c.occluders, mg);
        rtcReleaseGeometry(mg);
      }
      rtcCommitScene(c.occluders);
    }
    check_device(impl_->device, "building a camera's static geometry");
    impl_->camera_list.push_back(cam);
    impl_->cams.push_back(std::move(c));
  }
  // Columns each camera sees whole and unhidden (static): both ends in view, no occluder.
  for (auto& c : impl_->cams) {
    c.fully_seen.assign(std::size_t(g.nx()) * std::size_t(g.ny()), 0);
    c.scene = rtcNewScene(impl_->device);
    rtcSetSceneFlags(c.scene, RTC_SCENE_FLAG_ROBUST);
    rtcAttachGeometryByID(c.scene, c.frustum, kFrustum);
    if (c.shadow) rtcAttachGeometryByID(c.scene, c.shadow, kShadow);
    rtcCommitScene(c.scene);
    Scratch s;
    std::vector<std::uint64_t> seeing(std::size_t(g.words_per_row())), fg(seeing.size());
    for (int iy = 0; iy < g.ny(); ++iy)
      for (int ix = 0; ix < g.nx(); ++ix) {
        impl_->cast_column(c, s, ix, iy, seeing.data(), fg.data());
        int n = 0;
        for (auto w : seeing) n += std::popcount(w);
        c.fully_seen[std::size_t(iy) * std::size_t(g.nx()) + std::size_t(ix)] = n == g.nz();
      }
    rtcReleaseScene(c.scene);
    c.scene = nullptr;
  }
}

SilhouetteCarver::~SilhouetteCarver() = default;

const std::vector<Camera>& SilhouetteCarver::cameras() const { return impl_->camera_list; }

const CarveOptions& SilhouetteCarver::options() const { return impl_->options; }

CarveReport SilhouetteCarver::carve(const std::vector<cv::Mat>& masks, VoxelGrid& out) {
  Impl& I = *impl_;
  const VoxelGrid& g = I.volume;
  if (masks.size() != I.cams.size())
    throw Error(fmt::format("carve: {} masks for {} cameras", masks.size(), I.cams.size()));
  CarveReport report;
  for (std::size_t i = 0; i < I.cams.size(); ++i) {
    CameraState& c = I.cams[i];
    if (c.scene) rtcReleaseScene(c.scene);
    if (c.cone) rtcReleaseGeometry(c.cone);
    c.scene = nullptr;
    c.cone = nullptr;
    c.used = false;
    const cv::Mat& m = masks[i];
    if (m.empty()) {
      report.warnings.push_back(fmt::format("camera {}: no image this frame; carving from the others", c.cam.name));
      continue;
    }
    if (m.cols != c.cam.width || m.rows != c.cam.height)
      throw Error(fmt::format("camera {}: mask is {}x{} but the calibration says {}x{}", c.cam.name, m.cols, m.rows,
                              c.cam.width, c.cam.height));
    if (m.type() != CV_8UC1) throw Error(fmt::format("camera {}: mask must be 8-bit, one channel", c.cam.name));
    const auto polys = silhouette_polygons(m);
    if (polys.empty()) report.warnings.push_back(fmt::format("camera {}: empty mask (no foreground)", c.cam.name));
    std::vector<Eigen::Vector3f> v;
    std::vector<std::array<unsigned, 3>> t;
    c.sil_box.setEmpty();
    add_cones(c.cam, polys, v, t, &c.sil_box, g.origin().z(), g.max_corner().z());
    c.scene = rtcNewScene(I.device);
    rtcSetSceneFlags(c.scene, RTC_SCENE_FLAG_ROBUST);
    if (!t.empty()) {
      c.cone = triangle_geometry(I.device, v, t);
      rtcAttachGeometryByID(c.scene, c.cone, kCone);
    }
    rtcAttachGeometryByID(c.scene, c.frustum, kFrustum);
    if (c.shadow) rtcAttachGeometryByID(c.scene, c.shadow, kShadow);
    rtcCommitScene(c.scene);
    check_device(I.device, "building a frame's silhouette cones");
    c.used = true;
    ++report.cameras_used;
  }
  if (report.cameras_used < I.options.min_views)
    throw Error(fmt::format("carve: only {} camera(s) have an image this frame; at least {} must see a voxel",
                            report.cameras_used, I.options.min_views));
  out = VoxelGrid(g.origin(), g.voxel_size(), g.dims());
  const int wpr = g.words_per_row(), nplanes = I.nplanes, k = I.options.tolerance, m = I.options.min_views;
  const std::uint64_t last_mask = g.nz() % 64 ? (std::uint64_t(1) << (g.nz() % 64)) - 1 : ~std::uint64_t(0);
  std::atomic<std::int64_t> cast{0};
  auto work = [&](const tbb::blocked_range<int>& r) {
    Scratch& s = I.scratch.local();
    s.planes_against.assign(std::size_t(nplanes * wpr), 0);
    s.planes_seeing.assign(std::size_t(nplanes * wpr), 0);
    s.seeing.resize(std::size_t(wpr));
    s.fg.resize(std::size_t(wpr));
    std::vector<std::uint64_t> against(static_cast<std::size_t>(wpr));
    std::int64_t local_cast = 0;
    for (int iy = r.begin(); iy != r.end(); ++iy)
      for (int ix = 0; ix < g.nx(); ++ix) {
        const std::size_t col = std::size_t(iy) * std::size_t(g.nx()) + std::size_t(ix);
        const Eigen::Vector2d xy = g.centre(ix, iy, 0).head<2>();
        int certain_against = 0;
        for (const auto& c : I.cams)
          if (c.used && c.fully_seen[col] && !c.sil_box.contains(xy)) ++certain_against;
        if (certain_against > k) continue;  // the row stays empty
        ++local_cast;
        std::fill(s.planes_against.begin(), s.planes_against.end(), 0);
        std::fill(s.planes_seeing.begin(), s.planes_seeing.end(), 0);
        for (const auto& c : I.cams) {
          if (!c.used) continue;
          I.cast_column(c, s, ix, iy, s.seeing.data(), s.fg.data());
          for (int w = 0; w < wpr; ++w) against[std::size_t(w)] = s.seeing[std::size_t(w)] & ~s.fg[std::size_t(w)];
          add_to_counter(s.planes_seeing, nplanes, wpr, s.seeing.data());
          add_to_counter(s.planes_against, nplanes, wpr, against.data());
        }
        std::uint64_t* row = out.row(ix, iy);
        for (int w = 0; w < wpr; ++w) {
          std::uint64_t keep = ~counter_greater(s.planes_against, nplanes, wpr, w, k) &
                               counter_greater(s.planes_seeing, nplanes, wpr, w, m - 1);
          if (w == wpr - 1) keep &= last_mask;
          row[w] = keep;
        }
      }
    cast += local_cast;
  };
  I.arena.execute([&] { tbb::parallel_for(tbb::blocked_range<int>(0, g.ny(), 2), work); });
  report.columns_cast = cast.load();
  return report;
}

}  // namespace mocap::carve
