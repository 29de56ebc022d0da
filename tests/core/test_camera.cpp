// Camera model against independent numbers: a hand computation of the Bouguet model from the
// raw calibration text, OpenCV's projectPoints, round trips, and the camera centres that the
// bodytrack PROVENANCE.md states.
#include "mocap/camera.h"
#include "mocap/error.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <fmt/format.h>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include <fstream>
#include <vector>

using mocap::Camera;

namespace {

std::vector<double> raw_numbers(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

const std::filesystem::path kCalib = "bodytrack-sequenceB/sequenceB_1/CALIB";

}  // namespace

TEST_CASE("bodytrack calibration: projection matches a hand computation of the Bouguet model") {
  if (!mocap::test::have_data(kCalib)) return;
  for (int cam = 1; cam <= 4; ++cam) {
    const auto file = mocap::test::data_dir() / kCalib / ("Camera" + std::to_string(cam) + ".cal");
    const std::vector<double> n = raw_numbers(file);
    REQUIRE(n.size() == 25);
    const Camera c = mocap::read_bouguet_cal(file, 0.001, 640, 480);
    // The initial pelvis position of the sequence, in mm as the file's units.
    const double Xw[3] = {134.693, 940.095, 867.287};
    double Xc[3];
    for (int r = 0; r < 3; ++r)
      Xc[r] = n[10 + 3 * r] * Xw[0] + n[11 + 3 * r] * Xw[1] + n[12 + 3 * r] * Xw[2] + n[19 + r];
    const double x = Xc[0] / Xc[2], y = Xc[1] / Xc[2];
    const double r2 = x * x + y * y;
    const double k1 = n[5], k2 = n[6], p1 = n[7], p2 = n[8], k3 = n[9];
    const double rad = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
    const double xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
    const double yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
    const double u = n[0] * (xd + n[4] * yd) + n[2];
    const double v = n[1] * yd + n[3];
    const Eigen::Vector2d px = c.project(Eigen::Vector3d(Xw[0], Xw[1], Xw[2]) * 0.001);
    CHECK(px.x() == doctest::Approx(u).epsilon(1e-12));
    CHECK(px.y() == doctest::Approx(v).epsilon(1e-12));
    // The person stands in view of every camera.
    CHECK(c.in_image(px));
  }
}

TEST_CASE("bodytrack calibration: OpenCV's projectPoints agrees") {
  if (!mocap::test::have_data(kCalib)) return;
  const Camera c = mocap::read_bouguet_cal(mocap::test::data_dir() / kCalib / "Camera2.cal", 0.001, 640, 480);
  cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, c.skew * c.fx, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  cv::Mat D = (cv::Mat_<double>(1, 5) << c.kc[0], c.kc[1], c.kc[2], c.kc[3], c.kc[4]);
  cv::Mat R(3, 3, CV_64F), rvec;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R.at<double>(i, j) = c.R(i, j);
  cv::Rodrigues(R, rvec);
  cv::Mat tvec = (cv::Mat_<double>(3, 1) << c.T.x(), c.T.y(), c.T.z());
  std::vector<cv::Point3d> pts;
  for (double z : {0.1, 0.9, 1.7})
    for (double xw : {-0.6, 0.1, 0.8}) pts.emplace_back(xw, 0.9 + 0.2 * z, z);
  std::vector<cv::Point2d> out;
  cv::projectPoints(pts, rvec, tvec, K, D, out);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d p = c.project({pts[i].x, pts[i].y, pts[i].z});
    CHECK(p.x() == doctest::Approx(out[i].x).epsilon(1e-9));
    CHECK(p.y() == doctest::Approx(out[i].y).epsilon(1e-9));
  }
}

TEST_CASE("camera centres are -R^T T, where PROVENANCE.md puts them") {
  if (!mocap::test::have_data(kCalib)) return;
  const double expected[4][3] = {{2761, 2547, 2539}, {-2121, 2446, 2578}, {-2033, -1872, 2528}, {2854, -1892, 2535}};
  for (int cam = 0; cam < 4; ++cam) {
    const Camera c = mocap::read_bouguet_cal(
        mocap::test::data_dir() / kCalib / ("Camera" + std::to_string(cam + 1) + ".cal"), 0.001);
    const Eigen::Vector3d C = c.centre() * 1000.0;
    for (int a = 0; a < 3; ++a) CHECK(C[a] == doctest::Approx(expected[cam][a]).epsilon(0.001).scale(1000));
    // Independent of the formula: the centre maps to the camera origin.
    CHECK(c.to_camera(c.centre()).norm() < 1e-9);
  }
}

TEST_CASE("project / pixel_ray round trip below 1e-9 px, with strong distortion and skew") {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = 584.2;
  c.fy = 583.3;
  c.cx = 332.1;
  c.cy = 228.6;
  c.skew = 0.002;
  c.kc = {-0.3173, 0.1387, 0.0011, -0.0007, 0.01};
  c.R = Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.3, -0.8, 0.5).normalized()).toRotationMatrix();
  c.T = Eigen::Vector3d(0.2, -0.2, 4.5);
  double worst = 0;
  for (int v = 0; v < 480; v += 37)
    for (int u = 0; u < 640; u += 41) {
      const Eigen::Vector2d px(u + 0.25, v + 0.75);
      const mocap::Ray ray = c.pixel_ray(px);
      CHECK((ray.origin - c.centre()).norm() < 1e-12);
      const Eigen::Vector2d back = c.project(ray.origin + 3.0 * ray.direction);
      worst = std::max(worst, (back - px).norm());
    }
  CHECK(worst < 1e-9);
  CHECK(std::isnan(c.project(c.centre() - 2.0 * c.R.row(2).transpose()).x()));  // behind the camera
}

TEST_CASE("HumanEva-I .cal (22 numbers) and bad .cal files") {
  const auto dir = mocap::test::scratch_dir("cal");
  const auto good = dir / "C1.cal";
  {
    std::ofstream f(good);
    f << "1000 1001 320 240 0\n-0.1 0.01 0 0 0\n1 0 0 0 1 0 0 0 1\n100 -200 5000\n";
  }
  const Camera c = mocap::read_bouguet_cal(good);
  CHECK(c.fx == 1000);
  CHECK(c.T.z() == doctest::Approx(5.0));
  CHECK(c.project({0.1, 0.2, 0}).x() > 320);

  const auto wrong_count = dir / "short.cal";
  std::ofstream(wrong_count) << "1 2 3\n";
  CHECK_THROWS_WITH_AS(mocap::read_bouguet_cal(wrong_count), doctest::Contains("holds 3"), mocap::Error);
  const auto garbage = dir / "garbage.cal";
  std::ofstream(garbage) << "1000 1001\n320 abc\n";
  CHECK_THROWS_WITH_AS(mocap::read_bouguet_cal(garbage), doctest::Contains("garbage.cal:2: 'abc' is not a number"),
                       mocap::Error);
  const auto notrot = dir / "notrot.cal";
  std::ofstream(notrot) << "1000 1001 320 240 0 0 0 0 0 0 2 0 0 0 1 0 0 0 1 0 0 5000\n";
  CHECK_THROWS_WITH_AS(mocap::read_bouguet_cal(notrot), doctest::Contains("not a rotation"), mocap::Error);
  CHECK_THROWS_WITH_AS(mocap::read_bouguet_cal(dir / "missing.cal"), doctest::Contains("missing.cal: cannot open"),
                       mocap::Error);
  const auto badfocal = dir / "badfocal.cal";
  std::ofstream(badfocal) << "-5 1001 320 240 0 0 0 0 0 0 1 0 0 0 1 0 0 0 1 0 0 5000\n";
  CHECK_THROWS_WITH_AS(mocap::read_bouguet_cal(badfocal), doctest::Contains("focal length"), mocap::Error);
}

namespace {

// A camera with every lens model's terms set to values a real lens has, seen from 3-5 m.
Camera model_camera(int terms, bool fisheye) {
  Camera c;
  c.width = 1920;
  c.height = 1080;
  c.fx = 1100;
  c.fy = 1105;
  c.cx = 955;
  c.cy = 545;
  c.fisheye = fisheye;
  const double all[14] = {-0.08,   0.01,   0.0012,  -0.0009, -0.002,  0.01,  0.002,
                          -0.0005, 0.0015, -0.0004, 0.0011,  -0.0003, 0.004, -0.006};
  const double fish[4] = {0.04, -0.012, 0.002, -0.0003};
  for (int i = 0; i < terms; ++i) c.kc[std::size_t(i)] = fisheye ? fish[i] : all[i];
  c.R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, -0.9, 0.4).normalized()).toRotationMatrix();
  c.T = Eigen::Vector3d(0.3, -0.1, 4.0);
  return c;
}

}  // namespace

TEST_CASE("OpenCV's 8-, 12- and 14-term models and cv::fisheye: projectPoints agrees, rays round-trip") {
  for (const auto& model : {std::pair{8, false}, {12, false}, {14, false}, {4, true}}) {
    const int terms = model.first;
    const bool fisheye = model.second;
    CAPTURE(terms);
    CAPTURE(fisheye);
    Camera c = model_camera(terms, fisheye);
    CHECK(c.distortion_terms() == terms);
    const Eigen::AngleAxisd aa(c.R);
    const cv::Vec3d rvec(aa.angle() * aa.axis().x(), aa.angle() * aa.axis().y(), aa.angle() * aa.axis().z());
    const cv::Vec3d tvec(c.T.x(), c.T.y(), c.T.z());
    std::vector<cv::Point3d> X;
    for (int i = 0; i < 60; ++i)  // a cloud filling most of the image
      X.emplace_back(std::sin(i * 1.7) * 1.4, std::cos(i * 2.3) * 0.8, std::sin(i * 0.9) * 0.9);
    std::vector<cv::Point2d> ref;
    const cv::Matx33d K(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    if (fisheye) {
      cv::fisheye::projectPoints(X, ref, rvec, tvec, K, cv::Vec4d(c.kc[0], c.kc[1], c.kc[2], c.kc[3]));
    } else {
      std::vector<double> D(c.kc.begin(), c.kc.begin() + terms);
      cv::projectPoints(X, rvec, tvec, K, D, ref);
    }
    double worst = 0;
    int seen = 0;
    for (std::size_t i = 0; i < X.size(); ++i) {
      const Eigen::Vector2d p = c.project({X[i].x, X[i].y, X[i].z});
      worst = std::max(worst, (p - Eigen::Vector2d(ref[i].x, ref[i].y)).norm());
      seen += c.in_image(p);
    }
    CHECK(seen > 40);
    CHECK(worst < 1e-7);
    // pixel -> ray -> pixel, over the whole image, with skew too.
    c.skew = fisheye ? 0.001 : 0.0;
    double back = 0;
    for (int v = 0; v < c.height; v += 67)
      for (int u = 0; u < c.width; u += 91) {
        const Eigen::Vector2d px(u + 0.3, v + 0.6);
        const mocap::Ray ray = c.pixel_ray(px);
        back = std::max(back, (c.project(ray.origin + 2.5 * ray.direction) - px).norm());
      }
    CHECK(back < 1e-8);
  }
}

TEST_CASE("OpenCV FileStorage: 8, 12 and 14 terms and fisheye written and read back; wrong counts refused") {
  const auto dir = mocap::test::scratch_dir("opencv-models");
  for (const auto& model : {std::pair{8, false}, {12, false}, {14, false}, {4, true}}) {
    const int terms = model.first;
    const bool fisheye = model.second;
    CAPTURE(terms);
    const Camera c = model_camera(terms, fisheye);
    const auto file = dir / fmt::format("cam{}{}.yml", terms, fisheye ? "f" : "");
    mocap::write_opencv_camera(c, file);
    const Camera r = mocap::read_camera(file);
    CHECK(r.fisheye == fisheye);
    CHECK(r.kc == c.kc);
    const Eigen::Vector3d X(0.3, 0.2, 0.1);
    CHECK((r.project(X) - c.project(X)).norm() < 1e-9);
  }
  const std::string head =
      "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
      "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
      "rvec: [ 0., 0., 0. ]\nT: [ 0., 0., 2. ]\n";
  std::ofstream(dir / "six.yml") << head << "distortion_coefficients: [ 0., 0., 0., 0., 0., 0. ]\n";
  CHECK_THROWS_WITH_AS(mocap::read_camera(dir / "six.yml"), doctest::Contains("must hold 4, 5, 8, 12 or 14 numbers"),
                       mocap::Error);
  std::ofstream(dir / "fish5.yml") << head << "distortion_model: fisheye\n"
                                   << "distortion_coefficients: [ 0., 0., 0., 0., 0. ]\n";
  CHECK_THROWS_WITH_AS(mocap::read_camera(dir / "fish5.yml"), doctest::Contains("fisheye camera"), mocap::Error);
  std::ofstream(dir / "model.yml") << head << "distortion_model: kannala\n";
  CHECK_THROWS_WITH_AS(mocap::read_camera(dir / "model.yml"), doctest::Contains("distortion_model 'kannala'"),
                       mocap::Error);
  // ROS camera_info's name for the fisheye model.
  std::ofstream(dir / "equi.yml") << head << "distortion_model: equidistant\n"
                                  << "distortion_coefficients: [ 0.01, 0., 0., 0. ]\n";
  CHECK(mocap::read_camera(dir / "equi.yml").fisheye);
}

TEST_CASE("OpenCV FileStorage YAML and JSON: write, read back, refuse bad files") {
  const auto dir = mocap::test::scratch_dir("opencv-cam");
  Camera c;
  c.width = 800;
  c.height = 600;
  c.fx = 700;
  c.fy = 710;
  c.cx = 400;
  c.cy = 300;
  c.skew = 0.001;
  c.kc = {-0.2, 0.05, 0.001, -0.002, 0.003};
  c.R = Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  c.T = Eigen::Vector3d(0.5, -0.25, 3.0);
  for (const char* ext : {".yml", ".json"}) {
    const auto file = dir / (std::string("cam") + ext);
    mocap::write_opencv_camera(c, file);
    const Camera r = mocap::read_camera(file);
    CHECK(r.width == 800);
    CHECK(r.fx == doctest::Approx(700));
    CHECK(r.skew == doctest::Approx(0.001));
    CHECK((r.R - c.R).norm() < 1e-12);
    CHECK((r.T - c.T).norm() < 1e-12);
    const Eigen::Vector3d X(0.3, 0.2, 0.1);
    CHECK((r.project(X) - c.project(X)).norm() < 1e-9);
  }
  const auto rv = dir / "rvec.yml";
  std::ofstream(rv) << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
                       "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
                       "rvec: [ 0., 0., 0. ]\nT: [ 0., 0., 2. ]\n";
  CHECK(mocap::read_camera(rv).project({0, 0, 0}).x() == doctest::Approx(320));
  const auto noK = dir / "noK.yml";
  std::ofstream(noK) << "%YAML:1.0\n---\nimage_width: 640\n";
  CHECK_THROWS_WITH_AS(mocap::read_camera(noK), doctest::Contains("camera_matrix"), mocap::Error);
  const auto junk = dir / "junk.json";
  std::ofstream(junk) << "{ this is not json";
  CHECK_THROWS_AS(mocap::read_camera(junk), mocap::Error);
  CHECK_THROWS_WITH_AS(mocap::read_camera(dir / "cam.txt"), doctest::Contains("unknown calibration format"),
                       mocap::Error);
}
