// Rig calibration files (mocap/calibration.h): Qualisys .qca.txt and Pose2Sim/anipose
// Calib.toml, checked against projections computed by hand from the files' own numbers.
#include "mocap/calibration.h"
#include "mocap/dataset.h"
#include "mocap/error.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <Eigen/Geometry>
#include <fmt/format.h>
#include <opencv2/calib3d.hpp>

#include <cmath>
#include <fstream>
#include <numbers>

using namespace mocap;

namespace {

void put(const std::filesystem::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

// A Qualisys export of one camera: rotation rows r, centre in mm, intrinsics in pixels (the
// file holds them in 1/64 pixel), the image window left..right x top..bottom.
std::string qca_camera(const std::string& serial, const double r[9], const double centre_mm[3], double f, double cx,
                       double cy, double k1, int left = 0, int top = 0) {
  return fmt::format(
      "    <camera active=\"1\" serial=\"{}\" model=\"none\">\n"
      "      <fov_video bottom=\"{}\" left=\"{}\" right=\"{}\" top=\"{}\"/>\n"
      "      <transform r11=\"{}\" r12=\"{}\" r13=\"{}\" r21=\"{}\" r22=\"{}\" r23=\"{}\" r31=\"{}\" r32=\"{}\" "
      "r33=\"{}\" "
      "x=\"{}\" y=\"{}\" z=\"{}\"/>\n"
      "      <intrinsic centerPointU=\"{}\" centerPointV=\"{}\" focalLengthU=\"{}\" focalLengthV=\"{}\" "
      "radialDistortion1=\"{}\" radialDistortion2=\"0\" radialDistortion3=\"0\" skew=\"0\" tangentalDistortion1=\"0\" "
      "tangentalDistortion2=\"0\"/>\n    </camera>\n",
      serial, top + 799, left, left + 999, top, r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], centre_mm[0],
      centre_mm[1], centre_mm[2], (cx + left) * 64, (cy + top) * 64, f * 64, f * 64, k1);
}

std::string qca(const std::string& cameras) {
  return "<?xml version='1.0' encoding='ASCII'?>\n<calibration type=\"regular\">\n  <cameras>\n" + cameras +
         "  </cameras>\n</calibration>\n";
}

}  // namespace

TEST_CASE("Qualisys .qca.txt: centre in mm, axes as rows, y and z flipped, sub-pixel intrinsics") {
  const auto d = test::scratch_dir("calib-qca");
  // Camera A 5 m above the origin, its Qualisys axes the world's: it looks straight down.
  const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, above[3] = {0, 0, 5000};
  // Camera B at (4, 0, 1) m looking back along -x: its rows (x, y, z axes) in the world are
  // x = (0, 1, 0), y = (0, 0, 1) (up) and z = (1, 0, 0) (backwards, away from the origin).
  const double side[9] = {0, 1, 0, 0, 0, 1, 1, 0, 0}, at[3] = {4000, 0, 1000};
  put(d / "rig.qca.txt",
      qca(qca_camera("A", eye, above, 1000, 500, 400, 0) + qca_camera("B", side, at, 800, 480, 390, 0.1, 32, 16)));
  REQUIRE(is_rig_calibration(d / "rig.qca.txt"));
  const auto cams = read_rig_calibration(d / "rig.qca.txt");
  REQUIRE(cams.size() == 2);
  CHECK(cams[0].name == "A");
  CHECK(cams[0].width == 1000);
  CHECK(cams[0].height == 800);
  CHECK((cams[0].centre() - Eigen::Vector3d(0, 0, 5)).norm() < 1e-12);
  // A: (0.1, 0.2, 0) is 5 m in front; x_c = (0.1, -0.2, 5): u = 1000 * 0.02 + 500, v = 1000 * -0.04 + 400.
  const Eigen::Vector2d a = cams[0].project({0.1, 0.2, 0});
  CHECK(a.x() == doctest::Approx(520).epsilon(1e-12));
  CHECK(a.y() == doctest::Approx(360).epsilon(1e-12));
  // B: the world point (0, 0.5, 1.5) is 4 m ahead, 0.5 m right (its x), 0.5 m up (its -y):
  // x = 0.125, y = -0.125, r^2 = 0.03125, distortion 1 + 0.1 r^2; the window's left/top taken off.
  const Eigen::Vector2d b = cams[1].project({0, 0.5, 1.5});
  const double s = 1 + 0.1 * 0.03125;
  CHECK(b.x() == doctest::Approx(800 * 0.125 * s + 480).epsilon(1e-12));
  CHECK(b.y() == doctest::Approx(800 * -0.125 * s + 390).epsilon(1e-12));
  CHECK(read_rig_camera(d / "rig.qca.txt", "B").cx == doctest::Approx(480));
  CHECK_THROWS_WITH_AS(read_rig_camera(d / "rig.qca.txt", "C"), doctest::Contains("no camera 'C' in it (it has: A, B)"),
                       Error);
  // read_camera() picks the format by content, and asks which camera of two is meant.
  CHECK_THROWS_WITH_AS(read_camera(d / "rig.qca.txt"), doctest::Contains("holds 2 cameras (A, B)"), Error);
  put(d / "one.xml", qca(qca_camera("solo", eye, above, 1000, 500, 400, 0)));
  CHECK(read_camera(d / "one.xml").name == "solo");
}

TEST_CASE("the real Pose2Sim rig (Qualisys export): four cameras that all see the treadmill") {
  const std::filesystem::path rel = "mocap/pose2sim/Calib.qca.txt";
  if (!test::have_data(rel)) return;
  const auto cams = read_rig_calibration(test::data_dir() / rel);
  REQUIRE(cams.size() == 4);
  CHECK(cams[0].name == "cam01");
  CHECK(cams[3].name == "cam04");
  // cam01's numbers, from the file: focalLengthU 107599.671875 / 64, centerPointU 34110.316406 / 64,
  // the centre (1460.23, -1909.16, 1896.51) mm, a 1088 x 1920 window (0..1087 x 0..1919).
  CHECK(cams[0].fx == doctest::Approx(107599.671875 / 64));
  CHECK(cams[0].cx == doctest::Approx(34110.316406 / 64));
  CHECK(cams[0].width == 1088);
  CHECK(cams[0].height == 1920);
  CHECK((cams[0].centre() - Eigen::Vector3d(1.4602323709212087, -1.9091590482454608, 1.8965058524092062)).norm() <
        1e-9);
  CHECK(cams[0].kc[0] == doctest::Approx(-0.046183));
  // The person stands near the origin: a point 1 m up lies in front of every camera, in its image.
  for (const auto& c : cams) {
    CAPTURE(c.name);
    CHECK(c.to_camera({0, 0, 1}).z() > 1.0);
    CHECK(c.in_image(c.project({0, 0, 1})));
  }
}

TEST_CASE("Pose2Sim/anipose Calib.toml: Rodrigues rotation and metres, world to camera") {
  const auto d = test::scratch_dir("calib-toml");
  // Turned 90 degrees about z: R maps (1, 0, 0) to (0, 1, 0); T puts the origin 4 m ahead.
  put(d / "Calib.toml", fmt::format("[cam_1]\nname = \"left\"\nsize = [ 640.0, 480.0,]\n"
                                    "matrix = [ [ 600.0, 0.0, 320.0,], [ 0.0, 610.0, 240.0,], [ 0.0, 0.0, 1.0,],]\n"
                                    "distortions = [ 0.0, 0.0, 0.0, 0.0,]\nrotation = [ 0.0, 0.0, {},]\n"
                                    "translation = [ 0.0, 0.0, 4.0,]\nfisheye = false\n\n"
                                    "[cam_2]\nname = \"right\"\nsize = [ 640, 480,]\n"
                                    "matrix = [ [ 500.0, 0.0, 300.0,], [ 0.0, 500.0, 200.0,], [ 0.0, 0.0, 1.0,],]\n"
                                    "distortions = [ -0.2, 0.05, 0.001, 0.002,]\nrotation = [ 0.0, 0.0, 0.0,]\n"
                                    "translation = [ 0.1, 0.0, 3.0,]\nfisheye = false\n\n"
                                    "[metadata]\nadjusted = false\nerror = 0.0\n",
                                    std::numbers::pi / 2));
  REQUIRE(is_rig_calibration(d / "Calib.toml"));
  const Camera left = read_rig_camera(d / "Calib.toml", "left");
  // (1, 0, 0) -> (0, 1, 4): u = 320, v = 610 * 0.25 + 240.
  const Eigen::Vector2d p = left.project({1, 0, 0});
  CHECK(p.x() == doctest::Approx(320).epsilon(1e-12));
  CHECK(p.y() == doctest::Approx(610 * 0.25 + 240).epsilon(1e-12));
  const Camera right = read_rig_camera(d / "Calib.toml", "right");
  // (0.2, 0.3, 1) -> (0.3, 0.3, 4): x = y = 0.075, r^2 = 0.01125, OpenCV's k1 k2 p1 p2.
  const double x = 0.075, y = 0.075, r2 = 2 * x * x, radial = 1 - 0.2 * r2 + 0.05 * r2 * r2;
  const double xd = x * radial + 2 * 0.001 * x * y + 0.002 * (r2 + 2 * x * x);
  const double yd = y * radial + 0.001 * (r2 + 2 * y * y) + 2 * 0.002 * x * y;
  const Eigen::Vector2d q = right.project({0.2, 0.3, 1});
  CHECK(q.x() == doctest::Approx(500 * xd + 300).epsilon(1e-12));
  CHECK(q.y() == doctest::Approx(500 * yd + 200).epsilon(1e-12));
  // What mocap writes, it reads back: every camera of a rig, Rodrigues vectors and all.
  write_pose2sim_calibration({left, right}, d / "again.toml");
  const auto back = read_rig_calibration(d / "again.toml");
  REQUIRE(back.size() == 2);
  for (const Eigen::Vector3d& w :
       {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0.2, 0.3, 1), Eigen::Vector3d(-0.4, 0.1, 0.5)}) {
    CHECK((back[0].project(w) - left.project(w)).norm() < 1e-9);
    CHECK((back[1].project(w) - right.project(w)).norm() < 1e-9);
  }
}

TEST_CASE("Calib.toml with anipose's fisheye cameras and OpenCV's 8-term model, against OpenCV's projections") {
  const auto d = test::scratch_dir("calib-models");
  put(d / "Calib.toml",
      "[cam_1]\nname = \"fish\"\nsize = [1280, 960]\nmatrix = [[420, 0, 640], [0, 421, 480], [0, 0, 1]]\n"
      "distortions = [0.05, -0.01, 0.003, -0.0004]\nrotation = [0.1, -0.2, 0.05]\ntranslation = [0.2, 0.1, 2.5]\n"
      "fisheye = true\n\n"
      "[cam_2]\nname = \"wide\"\nsize = [1920, 1080]\nmatrix = [[900, 0, 960], [0, 905, 540], [0, 0, 1]]\n"
      "distortions = [-0.3, 0.09, 0.001, -0.002, -0.01, 0.02, 0.004, 0.001]\nrotation = [0.0, 0.3, 0.0]\n"
      "translation = [-0.5, 0.0, 3.0]\nfisheye = false\n");
  const auto cams = read_rig_calibration(d / "Calib.toml");
  REQUIRE(cams.size() == 2);
  CHECK(cams[0].fisheye);
  CHECK_FALSE(cams[1].fisheye);
  const std::vector<cv::Point3d> X = {{0, 0, 0}, {0.4, -0.3, 0.2}, {-0.6, 0.5, -0.4}, {0.9, 0.8, 0.1}};
  for (const auto& c : cams) {
    const cv::Matx33d K(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    const Eigen::AngleAxisd aa(c.R);
    const cv::Vec3d rvec(aa.angle() * aa.axis().x(), aa.angle() * aa.axis().y(), aa.angle() * aa.axis().z());
    const cv::Vec3d tvec(c.T.x(), c.T.y(), c.T.z());
    std::vector<cv::Point2d> ref;
    if (c.fisheye) {
      cv::fisheye::projectPoints(X, ref, rvec, tvec, K, cv::Vec4d(c.kc[0], c.kc[1], c.kc[2], c.kc[3]));
    } else {
      std::vector<double> D(c.kc.begin(), c.kc.begin() + 8);
      cv::projectPoints(X, rvec, tvec, K, D, ref);
    }
    for (std::size_t i = 0; i < X.size(); ++i) {
      const Eigen::Vector2d p = c.project({X[i].x, X[i].y, X[i].z});
      CHECK(p.x() == doctest::Approx(ref[i].x).epsilon(1e-9));
      CHECK(p.y() == doctest::Approx(ref[i].y).epsilon(1e-9));
    }
  }
  // Written back and read again: the same models and terms.
  write_pose2sim_calibration(cams, d / "again.toml");
  const auto back = read_rig_calibration(d / "again.toml");
  REQUIRE(back.size() == 2);
  CHECK(back[0].fisheye);
  CHECK(back[1].kc == cams[1].kc);
  for (const auto& x : X) {
    const Eigen::Vector3d w(x.x, x.y, x.z);
    CHECK((back[0].project(w) - cams[0].project(w)).norm() < 1e-9);
    CHECK((back[1].project(w) - cams[1].project(w)).norm() < 1e-9);
  }
}

namespace {

std::string cv_matrix(int rows, int cols, const std::vector<double>& v) {
  std::string data;
  for (std::size_t i = 0; i < v.size(); ++i) data += fmt::format("{}{:.17g}", i ? ", " : "", v[i]);
  return fmt::format("!!opencv-matrix\n   rows: {}\n   cols: {}\n   dt: d\n   data: [ {} ]\n", rows, cols, data);
}

}  // namespace

TEST_CASE("EasyMocap intri.yml + extri.yml: either file finds the other; projections by hand") {
  const auto d = test::scratch_dir("calib-easymocap");
  // As EasyMocap's write_intri / write_extri lay them out (cv2.FileStorage): names as a list,
  // then per camera K_, dist_ (1x5) and R_ (Rodrigues, 3x1), Rot_ (3x3), T_ (3x1, metres).
  const double a = 0.3;  // camera "02" is turned by 0.3 rad about y
  std::string intri = "%YAML:1.0\n---\nnames:\n   - \"01\"\n   - \"02\"\n";
  intri += "K_01: " + cv_matrix(3, 3, {1000, 0, 640, 0, 1010, 360, 0, 0, 1});
  intri += "dist_01: " + cv_matrix(1, 5, {-0.1, 0.02, 0, 0, 0});
  intri += "K_02: " + cv_matrix(3, 3, {800, 0, 600, 0, 800, 340, 0, 0, 1});
  intri += "dist_02: " + cv_matrix(1, 5, {0, 0, 0, 0, 0});
  std::string extri = "%YAML:1.0\n---\nnames:\n   - \"01\"\n   - \"02\"\n";
  extri += "R_01: " + cv_matrix(3, 1, {0, 0, 0});
  extri += "Rot_01: " + cv_matrix(3, 3, {1, 0, 0, 0, 1, 0, 0, 0, 1});
  extri += "T_01: " + cv_matrix(3, 1, {0.1, -0.2, 3});
  extri += "R_02: " + cv_matrix(3, 1, {0, a, 0});
  extri += "T_02: " + cv_matrix(3, 1, {0, 0, 4});
  put(d / "intri.yml", intri);
  put(d / "extri.yml", extri);
  REQUIRE(is_rig_calibration(d / "intri.yml"));
  REQUIRE(is_rig_calibration(d / "extri.yml"));
  for (const char* which : {"intri.yml", "extri.yml"}) {
    const auto cams = read_rig_calibration(d / which);
    REQUIRE(cams.size() == 2);
    CHECK(cams[0].name == "01");
    // (0.2, 0.1, 1) -> camera 01: (0.3, -0.1, 4), x = 0.075, y = -0.025, k1 = -0.1, k2 = 0.02.
    const double x = 0.075, y = -0.025, r2 = x * x + y * y, rad = 1 - 0.1 * r2 + 0.02 * r2 * r2;
    const Eigen::Vector2d p = cams[0].project({0.2, 0.1, 1});
    CHECK(p.x() == doctest::Approx(1000 * x * rad + 640).epsilon(1e-12));
    CHECK(p.y() == doctest::Approx(1010 * y * rad + 360).epsilon(1e-12));
    // (1, 0, 0) -> camera 02: R_y(0.3) (1, 0, 0) + (0, 0, 4) = (cos a, 0, 4 - sin a).
    const Eigen::Vector2d q = cams[1].project({1, 0, 0});
    CHECK(q.x() == doctest::Approx(800 * std::cos(a) / (4 - std::sin(a)) + 600).epsilon(1e-12));
    CHECK(q.y() == doctest::Approx(340).epsilon(1e-12));
  }
  // A dataset camera names the pair by either file and picks its camera by name.
  CHECK(read_rig_camera(d / "intri.yml", "02").fx == 800);
  // Errors name the file and the camera. A pair with one key renamed, in its own folder:
  auto renamed = [&](const char* folder, std::string text, const char* key, const char* as, bool in_intri) {
    text.replace(text.find(key), 4, as);
    const auto dir = test::scratch_dir(folder);
    put(dir / "intri.yml", in_intri ? text : intri);
    put(dir / "extri.yml", in_intri ? extri : text);
    return dir;
  };
  const auto bad = renamed("calib-easymocap-bad", intri, "K_02", "K_2x", true);
  CHECK_THROWS_WITH_AS(read_rig_calibration(bad / "intri.yml"), doctest::Contains("camera '02' needs 'K_02'"), Error);
  const auto alone = test::scratch_dir("calib-easymocap-alone");
  put(alone / "intri.yml", intri);
  CHECK_THROWS_WITH_AS(read_rig_calibration(alone / "intri.yml"), doctest::Contains("EasyMocap partner"), Error);
  const auto bad_t = renamed("calib-easymocap-bad-t", extri, "T_02", "X_02", false);
  CHECK_THROWS_WITH_AS(read_rig_calibration(bad_t / "extri.yml"), doctest::Contains("needs 'T_02'"), Error);
}

TEST_CASE("rig calibration files: each error names the file, the camera and what is wrong") {
  const auto d = test::scratch_dir("calib-errors");
  const std::string good_cam =
      "[cam_1]\nname = \"a\"\nsize = [640, 480]\nmatrix = [[600, 0, 320], [0, 600, 240], [0, 0, 1]]\n"
      "rotation = [0, 0, 0]\ntranslation = [0, 0, 3]\n";
  put(d / "fisheye.toml", good_cam + "distortions = [0, 0, 0, 0, 0]\nfisheye = true\n");
  CHECK_THROWS_WITH_AS(read_rig_calibration(d / "fisheye.toml"),
                       doctest::Contains("[cam_1]: a fisheye camera's 'distortions' must have 4 terms"), Error);
  put(d / "fisheye-word.toml", good_cam + "distortions = [0, 0, 0, 0]\nfisheye = \"yes\"\n");
  CHECK_THROWS_WITH_AS(read_rig_calibration(d / "fisheye-word.toml"),
                       doctest::Contains("'fisheye' must be true or false"), Error);
  put(d / "six.toml", good_cam + "distortions = [0, 0, 0, 0, 0, 0]\n");
  CHECK_THROWS_WITH_AS(read_rig_calibration(d / "six.toml"),
                       doctest::Contains("'distortions' must have 4, 5, 8, 12 or 14 terms"), Error);
  put(d / "broken.toml", good_cam + "distortions = [0, 0, 0, \n");
  CHECK_THROWS_WITH_AS(read_rig_calibration(d / "broken.toml"), doctest::Contains("broken.toml:"), Error);
  const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, above[3] = {0, 0, 5000};
  std::string cam = qca_camera("A", eye, above, 1000, 500, 400, 0);
  cam.replace(cam.find("r22=\"1\""), 7, "r22=\"x\"");
  put(d / "bad.qca.txt", qca(cam));
  CHECK_THROWS_WITH_AS(read_rig_calibration(d / "bad.qca.txt"),
                       doctest::Contains("camera 'A' <transform>: attribute 'r22' is 'x'"), Error);
  put(d / "open.qca.txt",
      "<?xml version='1.0'?>\n<calibration>\n<cameras>\n<camera serial=\"A\">\n<transform x=\"1\"/>\n");
  CHECK_THROWS_WITH_AS(read_rig_calibration(d / "open.qca.txt"), doctest::Contains("not closed"), Error);
  CHECK_THROWS_WITH_AS(read_rig_calibration(d / "absent.toml"), doctest::Contains("absent.toml: cannot open"), Error);
}

TEST_CASE("a dataset's cameras from one rig file, picked by name or calibration_camera") {
  const auto d = test::scratch_dir("calib-dataset");
  const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, above[3] = {0, 0, 5000}, beside[3] = {500, 0, 5000};
  put(d / "rig.qca.txt",
      qca(qca_camera("cam01", eye, above, 1000, 500, 400, 0) + qca_camera("cam02", eye, beside, 900, 500, 400, 0)));
  put(d / "dataset.toml",
      "name = \"rig\"\nframes = 1\n[volume]\nmin = [-1, -1, 0]\nmax = [1, 1, 2]\n"
      "[[camera]]\nname = \"cam01\"\ncalibration = \"rig.qca.txt\"\nmasks = \"m/%d.png\"\n"
      "[[camera]]\nname = \"top\"\ncalibration = \"rig.qca.txt\"\ncalibration_camera = \"cam02\"\nmasks = "
      "\"m/%d.png\"\n");
  const Dataset ds = Dataset::load(d);
  REQUIRE(ds.cameras.size() == 2);
  CHECK(ds.cameras[0].camera.fx == doctest::Approx(1000));
  CHECK(ds.cameras[1].camera.name == "top");
  CHECK(ds.cameras[1].camera.fx == doctest::Approx(900));
  // What save() writes keeps the choice (the rig file outside the new folder: by its absolute path).
  ds.save(d / "copy");
  CHECK(Dataset::load(d / "copy").cameras[1].camera.fx == doctest::Approx(900));
  put(d / "dataset.toml",
      "name = \"rig\"\nframes = 1\n[volume]\nmin = [-1, -1, 0]\nmax = [1, 1, 2]\n"
      "[[camera]]\nname = \"cam03\"\ncalibration = \"rig.qca.txt\"\nmasks = \"m/%d.png\"\n");
  CHECK_THROWS_WITH_AS(Dataset::load(d), doctest::Contains("no camera 'cam03' in it (it has: cam01, cam02)"), Error);
}

TEST_CASE("cv::calibrateCamera's intrinsics file with the pose from cv::solvePnP in a second file") {
  // What a user of OpenCV's calibration sample has: camera_matrix, distortion_coefficients and
  // the image size (beside keys mocap does not read); then the camera's pose from solvePnP on
  // known floor points, saved as rvec and tvec (millimetres, with translation_unit_m).
  const auto d = test::scratch_dir("calib-intrinsics-extrinsics");
  const cv::Matx33d K(1100, 0, 642.5, 0, 1095, 361.25, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(1, 5) << -0.21, 0.07, 0.0012, -0.0007, -0.011);
  const cv::Vec3d rvec_true(1.9, -0.4, 0.3), tvec_true(0.25, 0.6, 3.4);  // metres
  std::vector<cv::Point3d> world;
  for (int i = -2; i <= 2; ++i)
    for (int j = -2; j <= 2; ++j) world.emplace_back(0.3 * i, 0.3 * j, 0.05 * ((i * j) % 3));
  std::vector<cv::Point2d> seen;
  cv::projectPoints(world, rvec_true, tvec_true, K, D, seen);
  {
    cv::FileStorage fs((d / "intrinsics.yml").string(), cv::FileStorage::WRITE);
    fs << "calibration_time"
       << "2026-12-17"
       << "image_width" << 1280 << "image_height" << 720;
    fs << "flags" << 0 << "camera_matrix" << cv::Mat(K) << "distortion_coefficients" << D;
    fs << "avg_reprojection_error" << 0.21;
  }
  cv::Vec3d rvec, tvec;
  REQUIRE(cv::solvePnP(world, seen, K, D, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE));
  {
    cv::FileStorage fs((d / "pose.json").string(), cv::FileStorage::WRITE);
    fs << "rvec" << cv::Mat(rvec) << "tvec" << cv::Mat(tvec * 1000.0) << "translation_unit_m" << 0.001;
  }
  put(d / "dataset.toml",
      "name = \"pnp\"\nframes = 1\n[volume]\nmin = [-1, -1, 0]\nmax = [1, 1, 2]\n"
      "[[camera]]\nname = \"c1\"\ncalibration = \"intrinsics.yml\"\nextrinsics = \"pose.json\"\nmasks = "
      "\"m/%d.png\"\n");
  const Dataset ds = Dataset::load(d);
  REQUIRE(ds.cameras.size() == 1);
  const Camera& c = ds.cameras[0].camera;
  CHECK(c.width == 1280);
  CHECK(c.height == 720);
  double worst = 0;
  for (std::size_t i = 0; i < world.size(); ++i) {
    const Eigen::Vector2d px = c.project({world[i].x, world[i].y, world[i].z});
    worst = std::max(worst, std::hypot(px.x() - seen[i].x, px.y() - seen[i].y));
  }
  MESSAGE("worst difference from the observed pixels: " << worst << " px");
  CHECK(worst < 1e-4);
  // save() keeps both files, and what it writes loads to the same camera.
  ds.save(d / "copy");
  CHECK(Dataset::load(d / "copy").cameras[0].camera.T.isApprox(c.T, 1e-12));
  // The intrinsics alone: the message says what is missing and how to give it.
  put(d / "dataset.toml",
      "name = \"pnp\"\nframes = 1\n[volume]\nmin = [-1, -1, 0]\nmax = [1, 1, 2]\n"
      "[[camera]]\nname = \"c1\"\ncalibration = \"intrinsics.yml\"\nmasks = \"m/%d.png\"\n");
  CHECK_THROWS_WITH_AS(Dataset::load(d), doctest::Contains("intrinsics.yml: needs 'R' (3x3) or 'rvec'"), Error);
  // A pose in both files; an extrinsics file without T; one that is missing.
  write_opencv_camera(c, d / "full.yml");
  put(d / "dataset.toml",
      "name = \"pnp\"\nframes = 1\n[volume]\nmin = [-1, -1, 0]\nmax = [1, 1, 2]\n"
      "[[camera]]\nname = \"c1\"\ncalibration = \"full.yml\"\nextrinsics = \"pose.json\"\nmasks = \"m/%d.png\"\n");
  CHECK_THROWS_WITH_AS(Dataset::load(d), doctest::Contains("full.yml: holds a pose"), Error);
  {
    cv::FileStorage fs((d / "no-t.yml").string(), cv::FileStorage::WRITE);
    fs << "rvec" << cv::Mat(rvec);
  }
  put(d / "dataset.toml",
      "name = \"pnp\"\nframes = 1\n[volume]\nmin = [-1, -1, 0]\nmax = [1, 1, 2]\n"
      "[[camera]]\nname = \"c1\"\ncalibration = \"intrinsics.yml\"\nextrinsics = \"no-t.yml\"\nmasks = \"m/%d.png\"\n");
  CHECK_THROWS_WITH_AS(Dataset::load(d), doctest::Contains("no-t.yml: key 'T' (or 'tvec') must hold 3"), Error);
  put(d / "dataset.toml",
      "name = \"pnp\"\nframes = 1\n[volume]\nmin = [-1, -1, 0]\nmax = [1, 1, 2]\n"
      "[[camera]]\nname = \"c1\"\ncalibration = \"intrinsics.yml\"\nextrinsics = \"gone.yml\"\nmasks = \"m/%d.png\"\n");
  CHECK_THROWS_WITH_AS(Dataset::load(d), doctest::Contains("gone.yml"), Error);
  put(d / "rig.qca.txt", qca(qca_camera("c1", std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}.data(),
                                        std::array<double, 3>{0, 0, 5000}.data(), 1000, 500, 400, 0)));
  put(d / "dataset.toml",
      "name = \"pnp\"\nframes = 1\n[volume]\nmin = [-1, -1, 0]\nmax = [1, 1, 2]\n"
      "[[camera]]\nname = \"c1\"\ncalibration = \"rig.qca.txt\"\nextrinsics = \"pose.json\"\nmasks = \"m/%d.png\"\n");
  CHECK_THROWS_WITH_AS(Dataset::load(d), doctest::Contains("not a rig's calibration"), Error);
}
