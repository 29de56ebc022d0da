// The Embree carver against the brute-force reference, analytic visual hulls, the real
// bodytrack frame, occluders, segmentation and bad input.
#include "mocap/pipeline/frames.h"
#include "mocap/pipeline/scene.h"
#include "mocap/camera.h"
#include "mocap/carve/carver.h"
#include "mocap/carve/components.h"
#include "mocap/carve/mesh.h"
#include "mocap/carve/reference.h"
#include "mocap/carve/reprojection.h"
#include "mocap/carve/segmentation.h"
#include "mocap/error.h"
#include "mocap/rng.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <numbers>

using namespace mocap;
using namespace mocap::carve;

namespace {

const BodyModel& body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}

// Masks of an analytic solid: a pixel is foreground when its ray meets the solid.
template <class Hits>
std::vector<cv::Mat> solid_masks(const std::vector<Camera>& cams, Hits hits) {
  std::vector<cv::Mat> out;
  for (const auto& c : cams) {
    cv::Mat m(c.height, c.width, CV_8U, cv::Scalar(0));
    for (int v = 0; v < c.height; ++v)
      for (int u = 0; u < c.width; ++u)
        if (hits(c.centre(), c.pixel_ray({double(u), double(v)}).direction)) m.at<std::uint8_t>(v, u) = 255;
    out.push_back(m);
  }
  return out;
}

bool ray_hits_sphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& c, double r) {
  const Eigen::Vector3d oc = c - o;
  const double t = oc.dot(d);
  return t > 0 && (oc - t * d).squaredNorm() <= r * r;
}

bool ray_hits_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& lo,
                  const Eigen::Vector3d& hi) {
  double t0 = 0, t1 = 1e9;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1;
}

struct Agreement {
  double fraction;
  std::int64_t interior_mismatches, boundary, occupied_ref, occupied_fast;
};

Agreement compare(const VoxelGrid& fast, const VoxelGrid& ref, const VoxelGrid& boundary) {
  Agreement a{0, 0, 0, ref.count(), fast.count()};
  std::int64_t equal = 0;
  for (int z = 0; z < ref.nz(); ++z)
    for (int y = 0; y < ref.ny(); ++y)
      for (int x = 0; x < ref.nx(); ++x) {
        const bool same = fast.get(x, y, z) == ref.get(x, y, z);
        equal += same;
        if (boundary.get(x, y, z)) ++a.boundary;
        else if (!same) ++a.interior_mismatches;
      }
  a.fraction = double(equal) / double(ref.voxel_count());
  return a;
}

VoxelGrid room_volume(double vs) { return VoxelGrid::covering({-1.5, -1.5, 0.0}, {1.5, 1.5, 2.0}, vs); }

}  // namespace

TEST_CASE("rendered person: >= 99.5% agreement with the reference, exact away from silhouette boundaries") {
  const auto cams = pipeline::room_rig();
  const Eigen::VectorXd pose = pipeline::walking_pose(body(), 0.2, -0.1);
  const auto masks = pipeline::render_masks(body(), pose, cams);
  const VoxelGrid volume = room_volume(0.02);
  SilhouetteCarver carver(cams, volume);
  VoxelGrid fast, ref = volume;
  const CarveReport report = carver.carve(masks, fast);
  CHECK(report.warnings.empty());
  reference_carve(cams, masks, {}, carver.options(), ref);
  // "Boundary": the centre projects within 1 pixel of a silhouette or image edge in some camera
  // (the carver's polygons follow the pixels' edges to within half a pixel).
  const Agreement a = compare(fast, ref, boundary_voxels(cams, masks, volume, 1.0));
  MESSAGE("agreement " << a.fraction << ", occupied " << a.occupied_fast << " vs reference " << a.occupied_ref
                       << ", boundary voxels " << a.boundary << ", columns cast " << report.columns_cast);
  CHECK(a.fraction >= 0.995);
  CHECK(a.interior_mismatches == 0);
  CHECK(a.occupied_ref > 3000);
  CHECK(double(std::abs(a.occupied_fast - a.occupied_ref)) / double(a.occupied_ref) < 0.05);
}

TEST_CASE("carving is the same on 1 and 2 threads") {
  const auto cams = pipeline::room_rig();
  const auto masks = pipeline::render_masks(body(), pipeline::walking_pose(body()), cams);
  const VoxelGrid volume = room_volume(0.02);
  CarveOptions one, two;
  one.threads = 1;
  two.threads = 2;
  SilhouetteCarver a(cams, volume, {}, one), b(cams, volume, {}, two);
  VoxelGrid ga, gb;
  a.carve(masks, ga);
  b.carve(masks, gb);
  CHECK(ga.words() == gb.words());
}

TEST_CASE("a sphere and a box carve to within 5% of their exact visual hulls") {
  const auto cams = pipeline::room_rig();
  const VoxelGrid volume = VoxelGrid::covering({-0.6, -0.6, 0.3}, {0.6, 0.6, 1.5}, 0.01);
  const Eigen::Vector3d c(0.05, -0.03, 0.9);
  const double r = 0.3;
  const Eigen::Vector3d lo(-0.25, -0.15, 0.6), hi(0.2, 0.3, 1.2);
  struct Solid {
    const char* name;
    std::function<bool(const Eigen::Vector3d&, const Eigen::Vector3d&)> hits;
  };
  const Solid solids[] = {{"sphere", [&](const auto& o, const auto& d) { return ray_hits_sphere(o, d, c, r); }},
                          {"box", [&](const auto& o, const auto& d) { return ray_hits_box(o, d, lo, hi); }}};
  for (const auto& s : solids) {
    const auto masks = solid_masks(cams, s.hits);
    SilhouetteCarver carver(cams, volume);
    VoxelGrid g;
    carver.carve(masks, g);
    const double carved = double(g.count()) * std::pow(volume.voxel_size(), 3);
    // The exact visual hull, independently: a point is in it iff every camera's ray through it
    // meets the solid (all four cameras see this whole volume). Monte Carlo, 200k points.
    Rng rng(3, 0, 0, 0);
    const Eigen::Vector3d vlo = volume.origin(), vext = volume.max_corner() - volume.origin();
    int in = 0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d p = vlo + Eigen::Vector3d(rng.uniform(), rng.uniform(), rng.uniform()).cwiseProduct(vext);
      bool all = true;
      for (const auto& cam : cams) all = all && s.hits(cam.centre(), (p - cam.centre()).normalized());
      in += all;
    }
    const double hull = vext.prod() * in / n;
    MESSAGE(std::string(s.name) << ": carved " << carved * 1e3 << " L, exact visual hull " << hull * 1e3 << " L");
    CHECK(std::abs(carved - hull) / hull < 0.05);
  }
  // For scale: the sphere's hull from 4 views is larger than the sphere itself.
  CHECK(4.0 / 3.0 * std::numbers::pi * r * r * r > 0.1);
}

TEST_CASE("the real bodytrack frame carves to a person-sized hull") {
  const std::filesystem::path seq = "bodytrack-sequenceB/sequenceB_1";
  if (!test::have_data(seq)) return;
  std::vector<Camera> cams;
  std::vector<cv::Mat> masks, images;
  for (int c = 1; c <= 4; ++c) {
    const auto dir = test::data_dir() / seq;
    cams.push_back(read_bouguet_cal(dir / "CALIB" / fmt::format("Camera{}.cal", c), 0.001, 640, 480));
    cams.back().name = fmt::format("Camera{}", c);
    masks.push_back(pipeline::read_mask(dir / fmt::format("FG{}", c) / "image0000.bmp", 640, 480));
    images.push_back(pipeline::read_image(dir / fmt::format("CAM{}", c) / "image0000.bmp", 640, 480));
  }
  // 3 x 3 x 2 m around the sequence's initial pelvis position (134.7, 940.1) mm.
  const VoxelGrid volume = VoxelGrid::covering({-1.365, -0.56, 0.0}, {1.635, 2.44, 2.0}, 0.02);
  SilhouetteCarver carver(cams, volume);
  VoxelGrid raw;
  carver.carve(masks, raw);
  // The real masks hold spurious foreground (furniture seen by two cameras): the person is the
  // largest connected part of the hull.
  const VoxelGrid g = largest_component(raw);
  MESSAGE("raw hull " << raw.count() << " voxels, largest component " << g.count());
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (int z = 0; z < g.nz(); ++z)
    for (int y = 0; y < g.ny(); ++y)
      for (int x = 0; x < g.nx(); ++x)
        if (g.get(x, y, z)) {
          lo = lo.cwiseMin(g.centre(x, y, z));
          hi = hi.cwiseMax(g.centre(x, y, z));
        }
  const double litres = double(g.count()) * 8e-3;
  MESSAGE("bodytrack frame 0: " << g.count() << " voxels of 2 cm (" << litres << " L), bounding box mm ["
                                << lo.x() * 1e3 << ", " << lo.y() * 1e3 << ", " << lo.z() * 1e3 << "] .. ["
                                << hi.x() * 1e3 << ", " << hi.y() * 1e3 << ", " << hi.z() * 1e3 << "]");
  const Eigen::Vector3d size = hi - lo;
  CHECK(size.z() > 1.3);
  CHECK(size.z() < 2.0);
  CHECK(size.x() < 1.3);
  CHECK(size.y() < 1.3);
  CHECK(double(g.count()) > 0.8 * double(raw.count()));
  CHECK(litres > 30);
  CHECK(litres < 250);
  // The hull projected back onto the four images, side by side: carve_bodytrack.png in the
  // test's scratch folder (never the working tree).
  std::vector<cv::Mat> tiles;
  for (std::size_t c = 0; c < cams.size(); ++c) {
    cv::Mat rgb;
    cv::cvtColor(images[c], rgb, cv::COLOR_GRAY2BGR);
    cv::Mat overlay = rgb.clone();
    for (int z = 0; z < g.nz(); ++z)
      for (int y = 0; y < g.ny(); ++y)
        for (int x = 0; x < g.nx(); ++x)
          if (g.get(x, y, z)) {
            const Eigen::Vector2d p = cams[c].project(g.centre(x, y, z));
            cv::circle(overlay, {int(std::lround(p.x())), int(std::lround(p.y()))}, 2, {0, 200, 255}, cv::FILLED);
          }
    cv::addWeighted(rgb, 0.5, overlay, 0.5, 0, rgb);
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(masks[c].clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    cv::drawContours(rgb, contours, -1, {0, 255, 0}, 1);
    tiles.push_back(rgb);
  }
  cv::Mat top, bottom, all;
  cv::hconcat(tiles[0], tiles[1], top);
  cv::hconcat(tiles[2], tiles[3], bottom);
  cv::vconcat(top, bottom, all);
  const auto picture = test::scratch_dir("carve-bodytrack") / "carve_bodytrack.png";
  CHECK(cv::imwrite(picture.string(), all));
  MESSAGE("the hull over the four images: " << picture.string());
}

TEST_CASE("an occluder between a camera and the person: hidden parts are kept only with occluder handling") {
  const auto cams = pipeline::room_rig();
  const Eigen::Vector3d c(0, 0, 0.9);
  const double r = 0.25;
  // A box on the line from camera 1 to the sphere, hiding its lower half from that camera.
  const Eigen::Vector3d C1 = cams[0].centre();
  const Eigen::Vector3d mid = C1 + 0.55 * (c - C1);
  const Eigen::Vector3d blo = mid + Eigen::Vector3d(-0.4, -0.4, -0.6), bhi = mid + Eigen::Vector3d(0.4, 0.4, -0.1);
  auto masks = solid_masks(cams, [&](const auto& o, const auto& d) { return ray_hits_sphere(o, d, c, r); });
  // Camera 1 sees the box (static background), not the sphere, where the box is in front.
  for (int v = 0; v < cams[0].height; ++v)
    for (int u = 0; u < cams[0].width; ++u)
      if (ray_hits_box(C1, cams[0].pixel_ray({double(u), double(v)}).direction, blo, bhi))
        masks[0].at<std::uint8_t>(v, u) = 0;
  const VoxelGrid volume = VoxelGrid::covering({-0.5, -0.5, 0.4}, {0.5, 0.5, 1.4}, 0.02);
  SilhouetteCarver plain(cams, volume);
  SilhouetteCarver aware(cams, volume, {box_mesh(blo, bhi)});
  VoxelGrid g_plain, g_aware, g_ref = volume;
  plain.carve(masks, g_plain);
  aware.carve(masks, g_aware);
  reference_carve(cams, masks, {box_mesh(blo, bhi)}, aware.options(), g_ref);
  // Voxels of the sphere itself that camera 1 cannot see behind the box.
  std::int64_t hidden = 0, kept_plain = 0, kept_aware = 0, sphere = 0;
  for (int z = 0; z < volume.nz(); ++z)
    for (int y = 0; y < volume.ny(); ++y)
      for (int x = 0; x < volume.nx(); ++x) {
        const Eigen::Vector3d p = volume.centre(x, y, z);
        if ((p - c).norm() > r - 0.03) continue;
        ++sphere;
        if (!ray_hits_box(C1, (p - C1).normalized(), blo, bhi)) continue;
        ++hidden;
        kept_plain += g_plain.get(x, y, z);
        kept_aware += g_aware.get(x, y, z);
      }
  MESSAGE("sphere voxels " << sphere << ", hidden from camera 1: " << hidden << "; kept without occluder handling "
                           << kept_plain << ", with it " << kept_aware);
  REQUIRE(hidden > sphere / 5);
  CHECK(kept_plain < hidden / 10);
  CHECK(kept_aware == hidden);
  const Agreement a = compare(g_aware, g_ref, boundary_voxels(cams, masks, volume, 1.0));
  CHECK(a.fraction >= 0.995);
}

TEST_CASE("missing camera, empty mask, wrong size, a camera that cannot see the volume") {
  auto cams = pipeline::room_rig();
  const auto masks = pipeline::render_masks(body(), pipeline::walking_pose(body()), cams);
  const VoxelGrid volume = room_volume(0.04);
  SilhouetteCarver carver(cams, volume);
  VoxelGrid g4, g3;
  carver.carve(masks, g4);
  auto missing = masks;
  missing[2] = cv::Mat();
  const CarveReport r = carver.carve(missing, g3);
  REQUIRE(r.warnings.size() == 1);
  CHECK(r.warnings[0].find("camera C3: no image this frame") != std::string::npos);
  CHECK(r.cameras_used == 3);
  CHECK(g3.count() >= g4.count());  // fewer cameras carve less away
  auto empty = masks;
  empty[1] = cv::Mat(480, 640, CV_8U, cv::Scalar(0));  // a new buffer: assigning zeros() would write into masks[1]
  VoxelGrid ge;
  const CarveReport re = carver.carve(empty, ge);
  CHECK(re.warnings.size() == 1);
  CHECK(ge.count() < g4.count() / 10);  // camera 2 sees background everywhere it looks
  auto wrong = masks;
  cv::resize(masks[0], wrong[0], {320, 240});
  CHECK_THROWS_WITH_AS(carver.carve(wrong, ge),
                       doctest::Contains("camera C1: mask is 320x240 but the calibration says 640x480"), Error);
  // A camera turned away from the volume sees none of it and takes no part.
  auto away = cams;
  away[3] = look_at("away", {0, 0, 2.5}, {0, 0, 10.0}, 584, 640, 480);
  SilhouetteCarver carver_away(away, volume);
  REQUIRE(carver_away.notes().size() == 1);
  CHECK(carver_away.notes()[0].find("camera away: sees none of the volume") != std::string::npos);
  CHECK(carver.notes().empty());
  auto masks_away = masks;
  masks_away[3] = cv::Mat(480, 640, CV_8U, cv::Scalar(0));
  VoxelGrid ga;
  const CarveReport ra = carver_away.carve(masks_away, ga);
  MESSAGE("away: " << ga.count() << " cast " << ra.columns_cast << " used " << ra.cameras_used);
  CHECK(ga.count() >= g4.count());
  CHECK_THROWS_AS(carver.carve({masks[0]}, ge), Error);
}

TEST_CASE("bad files: unreadable image, corrupt mesh") {
  const auto dir = test::scratch_dir("carve-bad");
  std::ofstream(dir / "broken.png") << "not a png";
  CHECK_THROWS_WITH_AS(pipeline::read_mask(dir / "broken.png"),
                       doctest::Contains("broken.png: cannot decode the image"), Error);
  CHECK_THROWS_WITH_AS(pipeline::read_mask(dir / "absent.png"), doctest::Contains("absent.png: image not found"),
                       Error);
  cv::imwrite((dir / "small.png").string(), cv::Mat::zeros(10, 10, CV_8U));
  CHECK_THROWS_WITH_AS(pipeline::read_mask(dir / "small.png", 640, 480),
                       doctest::Contains("small.png: image is 10x10 but its camera is 640x480"), Error);
  std::ofstream(dir / "open.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  CHECK_THROWS_WITH_AS(read_obj(dir / "open.obj"), doctest::Contains("open.obj: the mesh is not a closed"), Error);
  std::ofstream(dir / "bad_index.obj") << "v 0 0 0\nv 1 0 0\nf 1 2 9\n";
  CHECK_THROWS_AS(read_obj(dir / "bad_index.obj"), Error);
  std::ofstream(dir / "cube.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\n"
                                     "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  const Mesh cube = read_obj(dir / "cube.obj", 0.5);
  CHECK(cube.triangles.size() == 12);
  CHECK(cube.vertices[7].x() == doctest::Approx(0.5));
}

TEST_CASE("segmentation: MOG2 finds a person against a noisy background and drops its shadow") {
  Rng rng(1, 0, 0, 0);
  auto frame = [&](bool person, bool shadow) {
    cv::Mat img(240, 320, CV_8U);
    for (int v = 0; v < img.rows; ++v)
      for (int u = 0; u < img.cols; ++u) {
        double base = 90 + 40 * std::sin(u * 0.05) * std::cos(v * 0.07);        // textured background
        if (shadow && u >= 180 && u < 240 && v >= 170 && v < 200) base *= 0.6;  // a cast shadow
        if (person && u >= 120 && u < 170 && v >= 60 && v < 200) base = 210;
        img.at<std::uint8_t>(v, u) = cv::saturate_cast<std::uint8_t>(base + 3 * rng.normal());
      }
    return img;
  };
  std::vector<cv::Mat> background;
  for (int i = 0; i < 30; ++i) background.push_back(frame(false, false));
  SegmentationOptions o;
  o.learning_rate = 0;
  Segmenter seg(o);
  seg.train(background);
  const cv::Mat m = seg.apply(frame(true, true));
  cv::Mat truth = cv::Mat::zeros(240, 320, CV_8U);
  truth(cv::Rect(120, 60, 50, 140)).setTo(255);
  const double inter = cv::countNonZero(m & truth), uni = cv::countNonZero(m | truth);
  MESSAGE("IoU with the person " << inter / uni << ", shadow pixels kept "
                                 << cv::countNonZero(m(cv::Rect(180, 170, 60, 30))));
  CHECK(inter / uni > 0.9);
  CHECK(cv::countNonZero(m(cv::Rect(180, 170, 60, 30))) < 60);
  CHECK_THROWS_AS(seg.apply(cv::Mat::zeros(10, 10, CV_8U)), Error);
}

TEST_CASE("the hull's reprojection: the pixels whose rays meet an occupied voxel, up to the boundary pixels") {
  // Blobs of voxels (three overlapping balls and a stray voxel) and two cameras, one with
  // distortion; the reference casts every pixel's ray against every occupied voxel's cube.
  VoxelGrid g = VoxelGrid::covering({-0.5, -0.5, 0.0}, {0.5, 0.5, 1.0}, 0.05);
  const std::vector<std::pair<Eigen::Vector3d, double>> balls = {
      {{0.0, 0.0, 0.5}, 0.25}, {{0.2, 0.1, 0.7}, 0.15}, {{-0.2, -0.1, 0.3}, 0.12}};
  for (int z = 0; z < g.nz(); ++z)
    for (int y = 0; y < g.ny(); ++y)
      for (int x = 0; x < g.nx(); ++x)
        for (const auto& [c, r] : balls)
          if ((g.centre(x, y, z) - c).norm() <= r) g.set(x, y, z);
  g.set(1, 1, 18);
  Camera a = look_at("a", {2.5, -1.0, 1.2}, {0, 0, 0.5}, 500, 400, 360);
  Camera b = look_at("b", {-0.8, 2.6, 0.4}, {0, 0, 0.5}, 420, 360, 400);
  b.kc[0] = -0.12;
  b.kc[1] = 0.03;
  const double h = g.voxel_size() / 2;
  std::vector<Eigen::Vector3d> centres;
  for (int z = 0; z < g.nz(); ++z)
    for (int y = 0; y < g.ny(); ++y)
      for (int x = 0; x < g.nx(); ++x)
        if (g.get(x, y, z)) centres.push_back(g.centre(x, y, z));
  for (const Camera& cam : {a, b}) {
    CAPTURE(cam.name);
    const cv::Mat fast = hull_silhouette(g, cam);
    REQUIRE(fast.size() == cv::Size(cam.width, cam.height));
    cv::Mat ref(cam.height, cam.width, CV_8U, cv::Scalar(0));
    for (int v = 0; v < cam.height; ++v)
      for (int u = 0; u < cam.width; ++u) {
        const Ray ray = cam.pixel_ray({double(u), double(v)});
        bool hit = false;
        for (std::size_t i = 0; i < centres.size() && !hit; ++i)
          hit = ray_hits_box(ray.origin, ray.direction, centres[i] - Eigen::Vector3d::Constant(h),
                             centres[i] + Eigen::Vector3d::Constant(h));
        if (hit) ref.at<std::uint8_t>(v, u) = 255;
      }
    const auto iou = mask_iou(fast, ref);
    REQUIRE(iou.has_value());
    // A mismatch may only sit on the reference's boundary (a pixel with a neighbour of the other value).
    cv::Mat dil, ero;
    cv::dilate(ref, dil, cv::Mat());
    cv::erode(ref, ero, cv::Mat());
    const cv::Mat boundary = dil != ero;
    const cv::Mat wrong = fast != ref;
    const int off_boundary = cv::countNonZero(wrong & ~boundary);
    MESSAGE(cam.name << ": IoU " << *iou << ", " << cv::countNonZero(ref) << " hull pixels, "
                     << cv::countNonZero(fast & ~ref) << " extra, " << cv::countNonZero(ref & ~fast) << " missing, "
                     << off_boundary << " of them off the boundary");
    CHECK(*iou > 0.995);
    CHECK(off_boundary == 0);
  }
  CHECK_FALSE(mask_iou(cv::Mat::zeros(4, 4, CV_8U), cv::Mat::zeros(4, 4, CV_8U)).has_value());
  CHECK(*mask_iou(cv::Mat(4, 4, CV_8U, cv::Scalar(255)), cv::Mat::zeros(4, 4, CV_8U)) == 0.0);
  CHECK_THROWS_AS(mask_iou(cv::Mat::zeros(4, 4, CV_8U), cv::Mat::zeros(5, 4, CV_8U)), Error);
}

TEST_CASE("a person who stays put: the clip's median keeps her; the refined background does not") {
  // A textured colour room. A block (a standing leg) stands at one place in 11 of 15 frames, so
  // the median holds it; another (a foot) is there in every frame. Each frame's exclusion mask
  // is where the person is, widened by 3 pixels, as mocap-run makes it from the tracked model.
  const int W = 200, H = 120;
  auto room = [](int u, int v) {
    const double t = 110 + 40 * std::sin(u * 0.05) * std::cos(v * 0.07);
    return cv::Vec3b(cv::saturate_cast<std::uint8_t>(t), cv::saturate_cast<std::uint8_t>(t + 12),
                     cv::saturate_cast<std::uint8_t>(t - 12));
  };
  const cv::Rect leg(40, 20, 20, 80), foot(120, 90, 24, 16);
  const cv::Vec3b skin(60, 110, 200);
  std::vector<cv::Mat> clip, exclude;
  cv::Mat truth_bg(H, W, CV_8UC3);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) truth_bg.at<cv::Vec3b>(v, u) = room(u, v);
  for (int i = 0; i < 15; ++i) {
    cv::Mat img = truth_bg.clone(), ex(H, W, CV_8U, cv::Scalar(0));
    if (i < 11) {
      img(leg).setTo(skin);
      ex(leg) = 255;
    }
    img(foot).setTo(skin);
    ex(foot) = 255;
    cv::dilate(ex, ex, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
    clip.push_back(img);
    exclude.push_back(ex);
  }
  cv::Mat unknown;
  const cv::Mat bg = refined_background(clip, exclude, 3, &unknown);
  const cv::Mat plain = median_image(clip);
  auto mean_diff = [&](const cv::Mat& a, const cv::Rect& r) {
    cv::Mat d;
    cv::absdiff(a(r), truth_bg(r), d);
    const cv::Scalar m = cv::mean(d);
    return (m[0] + m[1] + m[2]) / 3;
  };
  // The leg's pixels are free in 4 frames: their median is the room, to the level.
  CHECK(mean_diff(plain, leg) > 40);
  CHECK(mean_diff(bg, leg) == 0);
  // The foot's are never free: unknown, filled from the room around them, close to it.
  CHECK(cv::countNonZero(unknown(foot)) == foot.area());
  CHECK(cv::countNonZero(unknown(leg)) == 0);
  MESSAGE("foot filled from around it: mean difference " << mean_diff(bg, foot) << " levels");
  CHECK(mean_diff(bg, foot) < 12);
  // Segmented against each, a frame with the leg: the plain median loses it, the refined keeps it.
  SegmentationOptions o;
  Segmenter with_plain(o), with_refined(o);
  with_plain.train_from_clip(clip);
  with_refined.set_clip_background(bg);
  cv::Mat truth(H, W, CV_8U, cv::Scalar(0));
  truth(leg) = 255;
  cv::Mat test = truth_bg.clone();
  test(leg).setTo(skin);
  CHECK(*mask_iou(with_refined.apply(test), truth) > 0.9);
  CHECK(cv::countNonZero(with_plain.apply(test)(leg)) < leg.area() / 10);
  // Bad input.
  CHECK_THROWS_WITH(refined_background(clip, {exclude.begin(), exclude.end() - 1}, 3),
                    doctest::Contains("15 frames but 14 exclusion masks"));
  std::vector<cv::Mat> all(15, cv::Mat(H, W, CV_8U, cv::Scalar(255)));
  CHECK_THROWS_WITH(refined_background(clip, all, 3), doctest::Contains("every pixel is excluded"));
  std::vector<cv::Mat> small = exclude;
  small[2] = cv::Mat(H / 2, W, CV_8U, cv::Scalar(0));
  CHECK_THROWS_WITH(refined_background(clip, small, 3), doctest::Contains("exclusion mask 2"));
  CHECK_THROWS(with_plain.set_clip_background(cv::Mat()));
}

TEST_CASE("refined background: the room's frames agree, a person the exclusion missed does not") {
  // An arm over a patch of the room in 10 of 16 frames, which the exclusion leaves free (the
  // tracked model missed it); she moves, so the arm's shade differs from frame to frame (5
  // shades 10 levels apart, each in 2 frames). The room shows in the other 6 frames, with sensor
  // noise of +-2 levels.
  const int W = 60, H = 40;
  const cv::Rect arm(20, 10, 16, 20);
  std::vector<cv::Mat> clip, exclude;
  const cv::Mat free(H, W, CV_8U, cv::Scalar(0));
  for (int i = 0; i < 16; ++i) {
    cv::Mat img(H, W, CV_8UC3);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const int noise = (u * 7 + v * 13 + i * 5) % 5 - 2;
        img.at<cv::Vec3b>(v, u) =
            cv::Vec3b(cv::saturate_cast<std::uint8_t>(150 + noise), cv::saturate_cast<std::uint8_t>(160 + noise),
                      cv::saturate_cast<std::uint8_t>(170 + noise));
      }
    if (i % 8 >= 3) {  // frames 3-7 and 11-15
      const int shade = 210 - 10 * (i % 8);
      img(arm).setTo(cv::Vec3b(std::uint8_t(shade - 80), std::uint8_t(shade - 40), std::uint8_t(shade)));
    }
    clip.push_back(img);
    exclude.push_back(free);
  }
  auto error = [&](const cv::Mat& bg) {
    cv::Mat d;
    cv::absdiff(bg(arm), cv::Scalar(150, 160, 170), d);
    double worst = 0;
    cv::minMaxLoc(d.reshape(1), nullptr, &worst);
    return worst;
  };
  // The median of all free frames is the arm's (10 of 16), with or without the others.
  CHECK(error(refined_background(clip, exclude, 3)) > 40);
  // The largest group within 12 levels of brightness: the room's 6 frames (two of the arm's
  // shades at most agree that well: 4 frames).
  cv::Mat unknown;
  const cv::Mat bg = refined_background(clip, exclude, 3, &unknown, 12);
  CHECK(error(bg) <= 2);
  CHECK(cv::countNonZero(unknown) == 0);
  // A group smaller than min_samples is unknown, filled from around it.
  cv::Mat none;
  refined_background(clip, exclude, 7, &none, 12);
  CHECK(cv::countNonZero(none(arm)) == arm.area());
  // Widened exclusions that leave the arm's patch free in no frame: with the narrow ones as the
  // fallback, the patch comes from the frames those leave free (the room's group again), not
  // from around it.
  std::vector<cv::Mat> wide(16, cv::Mat(H, W, CV_8U, cv::Scalar(0)));
  for (auto& m : wide) {
    m = m.clone();
    m(arm) = 255;
  }
  cv::Mat wide_unknown;
  refined_background(clip, wide, 3, &wide_unknown, 12);
  CHECK(cv::countNonZero(wide_unknown(arm)) == arm.area());
  const cv::Mat from_narrow = refined_background(clip, wide, 3, &wide_unknown, 12, &exclude);
  CHECK(cv::countNonZero(wide_unknown) == 0);
  CHECK(error(from_narrow) <= 2);
  const std::vector<cv::Mat> one(1, free);
  CHECK_THROWS_WITH(refined_background(clip, wide, 3, nullptr, 12, &one),
                    doctest::Contains("16 frames but 1 fallback"));
  CHECK_THROWS_WITH(refined_background(clip, exclude, 3, nullptr, -1), doctest::Contains("must be >= 0"));
}

TEST_CASE("segmentation without plates: the clip's colour median, hysteresis, shadows and holes") {
  // A textured colour room; a person who walks across it (so every pixel shows the room in most
  // frames) and whose colour differs from the room in hue only (the same grey level), with a
  // faint arm joined to the body, a small hole, and a shadow cast beside her; and a faint blob
  // on its own.
  Rng rng(3, 0, 0, 0);
  const int W = 320, H = 240;
  auto room = [&](int u, int v) {
    const double t = 100 + 40 * std::sin(u * 0.05) * std::cos(v * 0.07);
    return cv::Vec3d(t, t + 10, t - 10);  // B, G, R
  };
  struct Scene {
    cv::Mat image, truth;
  };
  auto frame = [&](int left, bool extras) {
    Scene s{cv::Mat(H, W, CV_8UC3), cv::Mat::zeros(H, W, CV_8U)};
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        cv::Vec3d c = room(u, v);
        const bool body = u >= left && u < left + 40 && v >= 50 && v < 200 &&
                          !(u >= left + 15 && u < left + 24 && v >= 100 && v < 109);
        const bool arm = extras && u >= left + 40 && u < left + 80 && v >= 80 && v < 90;
        if (body) {
          const double g = 0.299 * c[2] + 0.587 * c[1] + 0.114 * c[0];  // keep the grey level, change the hue
          c = cv::Vec3d(g + 45, g - 20, g + 5);
        } else if (arm) {
          c += cv::Vec3d(16, -16, 16);  // under the strong threshold, over the weak one
        } else if (extras && u >= 200 && u < 240 && v >= 180 && v < 220) {
          c *= 0.6;  // a shadow: the room darkened
        } else if (extras && u >= 280 && u < 300 && v >= 20 && v < 40) {
          c += cv::Vec3d(16, -16, 16);  // faint, and touching no seed
        }
        for (int k = 0; k < 3; ++k)
          s.image.at<cv::Vec3b>(v, u)[k] = cv::saturate_cast<std::uint8_t>(c[k] + 2 * rng.normal());
        if (body || arm) s.truth.at<std::uint8_t>(v, u) = 255;
      }
    return s;
  };
  std::vector<cv::Mat> clip, grey_clip;
  for (int i = 0; i < 15; ++i) {
    clip.push_back(frame(10 + 20 * i, false).image);
    cv::Mat g;
    cv::cvtColor(clip.back(), g, cv::COLOR_BGR2GRAY);
    grey_clip.push_back(g);
  }
  const Scene test = frame(120, true);
  SegmentationOptions o;
  o.fill_holes = 200;
  Segmenter seg(o);
  seg.train_from_clip(clip);
  REQUIRE(seg.clip_background().type() == CV_8UC3);
  const cv::Mat m = seg.apply(test.image);
  const double iou = *mask_iou(m, test.truth);
  const int shadow = cv::countNonZero(m(cv::Rect(200, 180, 40, 40)));
  const int lone = cv::countNonZero(m(cv::Rect(280, 20, 20, 20)));
  const int arm = cv::countNonZero(m(cv::Rect(160, 80, 40, 10)));
  const int hole = cv::countNonZero(m(cv::Rect(135, 100, 9, 9)));
  MESSAGE("colour: IoU " << iou << ", shadow " << shadow << ", lone blob " << lone << ", arm " << arm << "/400, hole "
                         << hole << "/81");
  CHECK(iou > 0.95);
  CHECK(shadow < 40);
  CHECK(lone == 0);
  CHECK(arm > 360);
  CHECK(hole == 81);
  // The hole stays open when it is larger than fill_holes; the shadow shows when not suppressed.
  o.fill_holes = 50;
  o.suppress_shadows = false;
  Segmenter plain(o);
  plain.train_from_clip(clip);
  const cv::Mat p = plain.apply(test.image);
  CHECK(cv::countNonZero(p(cv::Rect(135, 100, 9, 9))) < 40);  // the closing rounds its corners
  CHECK(cv::countNonZero(p(cv::Rect(200, 180, 40, 40))) > 1500);
  // Grey frames lose a person who differs from the room in hue alone.
  Segmenter grey(SegmentationOptions{});
  grey.train_from_clip(grey_clip);
  cv::Mat g;
  cv::cvtColor(test.image, g, cv::COLOR_BGR2GRAY);
  const double grey_iou = *mask_iou(grey.apply(g), test.truth);
  MESSAGE("grey: IoU " << grey_iou);
  CHECK(grey_iou < 0.5);
  // A colour image against a grey background is refused.
  CHECK_THROWS_AS(grey.apply(test.image), Error);
  o.clip_low_threshold = 30;
  CHECK_THROWS_AS(o.validate(), Error);
}
