// The dataset reader and the CSV formats of poses and joints.
#include "mocap/camera.h"
#include "mocap/bodytrack.h"
#include "mocap/dataset.h"
#include "mocap/error.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>
#include <fmt/format.h>

#include <fstream>

using namespace mocap;

namespace {

const BodyModel& body() {
  static const BodyModel b = BodyModel::load(test::config_dir() / "body" / "default.toml");
  return b;
}

std::filesystem::path make_dataset(const std::string& name, const std::string& extra_camera = "",
                                   const std::string& top = "frames = 3\n") {
  const auto dir = test::scratch_dir("dataset-" + name);
  std::filesystem::create_directories(dir / "calib");
  Camera c = look_at("C1", {2.5, 2.2, 2.5}, {0, 0, 0.9}, 584, 640, 480);
  write_opencv_camera(c, dir / "calib" / "C1.yml");
  std::ofstream(dir / "dataset.toml")
      << "name = \"" << name << "\"\nfps = 60\n"
      << top
      << "[volume]\nmin = [-1.5, -1.5, 0]\nmax = [1.5, 1.5, 2]\nvoxel_size = 0.02\n"
         "[[camera]]\nname = \"C1\"\ncalibration = \"calib/C1.yml\"\nmasks = \"masks/C1/%04d.png\"\n"
      << extra_camera;
  return dir;
}

}  // namespace

TEST_CASE("a valid dataset reads whole") {
  const Dataset d = Dataset::load(make_dataset("ok"));
  CHECK(d.name == "ok");
  CHECK(d.fps == 60);
  CHECK(d.frames == 3);
  REQUIRE(d.cameras.size() == 1);
  CHECK(d.cameras[0].camera.width == 640);
  CHECK(d.mask_path(0, 2).filename() == "0002.png");
  CHECK(d.image_path(0, 2).empty());
  CHECK(frame_file("img_%06d.bmp", 42) == "img_000042.bmp");
}

TEST_CASE("dataset errors name the file, line and key") {
  CHECK_THROWS_WITH_AS(Dataset::load(make_dataset("noframes", "", "")), doctest::Contains("key 'frames': is required"),
                       Error);
  CHECK_THROWS_WITH_AS(
      Dataset::load(make_dataset("badsize", "width = 800\n")),
      doctest::Contains("key 'camera[0].width': image size 800x480 differs from the calibration's 640x480"), Error);
  CHECK_THROWS_WITH_AS(Dataset::load(make_dataset("typo", "maskz = \"x\"\n")),
                       doctest::Contains("unknown key 'camera[0].maskz'"), Error);
  {
    const auto dir = make_dataset("nocal");
    std::filesystem::remove(dir / "calib" / "C1.yml");
    CHECK_THROWS_WITH_AS(Dataset::load(dir), doctest::Contains("key 'camera[0].calibration'"), Error);
  }
  {
    const auto dir = make_dataset("pattern");
    std::ofstream(dir / "dataset.toml", std::ios::app) << "";
    std::string t;
    {
      std::ifstream in(dir / "dataset.toml");
      std::stringstream ss;
      ss << in.rdbuf();
      t = ss.str();
    }
    t.replace(t.find("%04d"), 4, "%s");
    std::ofstream(dir / "dataset.toml") << t;
    CHECK_THROWS_WITH_AS(Dataset::load(dir), doctest::Contains("only %d fields"), Error);
  }
  CHECK_THROWS_WITH_AS(Dataset::load("/no/such/dataset"), doctest::Contains("dataset folder not found"), Error);
}

TEST_CASE("poses and joints CSV: round trip, units, and bad files") {
  const auto dir = test::scratch_dir("csv");
  std::vector<Eigen::VectorXd> poses = {body().standing_pose(), body().standing_pose(0.3, -0.2)};
  poses[1][body().dof_index("lknee_flex")] = 0.5;
  write_poses_csv(dir / "poses.csv", body(), poses);
  const auto back = read_poses_csv(dir / "poses.csv", body(), 2);
  CHECK((back[1] - poses[1]).cwiseAbs().maxCoeff() < 1e-6);
  {
    std::ifstream in(dir / "poses.csv");
    std::string header, row0;
    std::getline(in, header);
    CHECK(header.rfind("frame,root_tx,root_ty", 0) == 0);
  }
  std::vector<JointPositions> joints = {body().joint_positions(poses[0]), body().joint_positions(poses[1])};
  write_joints_csv(dir / "joints.csv", joints);
  const auto jb = read_joints_csv(dir / "joints.csv", 2);
  CHECK((jb[1][5] - joints[1][5]).norm() < 1e-6);
  CHECK_THROWS_WITH_AS(read_joints_csv(dir / "joints.csv", 3),
                       doctest::Contains("2 frames of joints, the dataset has 3"), Error);
  std::ofstream(dir / "bad.csv") << "frame,pelvis_x\n0,1\n";
  CHECK_THROWS_WITH_AS(read_joints_csv(dir / "bad.csv"),
                       doctest::Contains("bad.csv:1: the header lacks column 'pelvis_y'"), Error);
  std::ofstream(dir / "badpose.csv") << "frame,root_tx\n";
  CHECK_THROWS_WITH_AS(read_poses_csv(dir / "badpose.csv", body()), doctest::Contains("lacks DoF 'root_ty'"), Error);
  {
    std::string h = "frame";
    for (const auto& d : body().dofs()) h += "," + d.name;
    std::ofstream f(dir / "nan.csv");
    f << h << "\n0";
    for (int i = 0; i < body().dof_count(); ++i) f << (i == 4 ? ",abc" : ",0");
    f << "\n";
  }
  CHECK_THROWS_WITH_AS(read_poses_csv(dir / "nan.csv", body()),
                       doctest::Contains("nan.csv:2: column 'root_pitch': 'abc' is not a number"), Error);
}

TEST_CASE("PARSEC bodytrack's layout reads as a dataset, with the subject's proportions") {
  const std::filesystem::path rel = "bodytrack-sequenceB/sequenceB_1";
  if (!test::have_data(rel / "CALIB" / "Camera1.cal")) return;
  const Dataset d = Dataset::load(test::data_dir() / rel);
  CHECK(d.body_shape.has_value());
  CHECK(d.frames == 1);
  REQUIRE(d.cameras.size() == 4);
  CHECK(d.cameras[0].camera.width == 640);
  CHECK(d.cameras[2].camera.height == 480);
  CHECK(std::filesystem::exists(d.image_path(3, 0)));
  CHECK(std::filesystem::exists(d.mask_path(1, 0)));
  // The camera centres of PROVENANCE.md (mm), the volume between them.
  CHECK((d.cameras[0].camera.centre() - Eigen::Vector3d(2.761, 2.547, 2.539)).norm() < 0.01);
  CHECK(d.volume_min.z() == 0.0);
  CHECK(d.volume_max.x() < 2.854);
  REQUIRE(d.body_shape);
  const BodyModel b = bodytrack_body(*d.body_shape, body());
  const auto j = b.joint_positions(b.zero_pose());
  // Its lengths (PROVENANCE.md, to 0.1 mm): left thigh 424.8 and right 393.6 mm (averaged), shins 449.1 and 464.7, head
  // 268.
  CHECK((j[10] - j[9]).norm() == doctest::Approx((0.4248 + 0.3936) / 2).epsilon(1e-3));
  CHECK((j[11] - j[10]).norm() == doctest::Approx((0.4491 + 0.4647) / 2).epsilon(1e-3));
  CHECK((j[2] - j[1]).norm() == doctest::Approx(0.268).epsilon(1e-3));
  CHECK(b.links()[std::size_t(b.link_index("torso"))].shape->e1 == 0.4);
}

TEST_CASE("a bodytrack body shape file with a wrong count or a bad number is refused, naming it") {
  const auto d = test::scratch_dir("bodytrack-shape");
  std::ofstream(d / "short.txt") << "1 2 3\n";
  CHECK_THROWS_WITH_AS(bodytrack_body_scales(d / "short.txt", body()), doctest::Contains("short.txt: 3 numbers"),
                       Error);
  std::ofstream(d / "bad.txt") << "1\n2\nx7\n";
  CHECK_THROWS_WITH_AS(bodytrack_body_scales(d / "bad.txt", body()),
                       doctest::Contains("bad.txt:3: 'x7' is not a number"), Error);
  std::filesystem::create_directories(d / "seq" / "CALIB");
  std::filesystem::create_directories(d / "seq" / "CAM1");
  CHECK_THROWS_WITH_AS(Dataset::load(d / "seq"), doctest::Contains("no CALIB/Camera1.cal"), Error);
}

TEST_CASE("Dataset::save writes what Dataset::load reads back: hostile names, paths, occluders, sizes") {
  const auto dir = test::scratch_dir("dataset-save");
  std::filesystem::create_directories(dir / "calib");
  std::filesystem::create_directories(dir / "bg");
  Dataset d;
  d.name = "a \"quoted\" name with \\ backslash, tab\t and é";
  d.fps = 59.94;
  d.frames = 7;
  d.first_frame = 3;
  d.volume_min = {-1.25, -0.1, 0};
  d.volume_max = {1.5, 2.0000000000000004, 2.1};
  d.voxel_size = 0.015;
  for (int k = 0; k < 2; ++k) {
    DatasetCamera c;
    c.camera = look_at(k == 0 ? "left \"cam\"" : "right", {2.5, 2.2 - 4.4 * k, 2.5}, {0, 0, 0.9}, 584, 640, 480);
    c.calibration = dir / "calib" / fmt::format("c{}.yml", k);
    write_opencv_camera(c.camera, c.calibration);
    c.masks = fmt::format("masks/{}/%04d.png", k);
    if (k == 1) {
      c.images = "images/1/%04d.png";
      c.background = {dir / "bg" / "0.png"};
      std::ofstream(c.background[0]) << "x";
      c.size_given = true;
    }
    d.cameras.push_back(c);
  }
  std::ofstream(dir / "box.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  d.occluders.push_back({dir / "box.obj", 0.5});
  std::ofstream(dir / "init.csv") << "x\n";
  d.initial_pose = dir / "init.csv";
  d.save(dir, "line one\nline two");
  const std::string text = [&] {
    std::ifstream in(dir / "dataset.toml");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  CHECK(text.rfind("# line one\n# line two\n", 0) == 0);
  CHECK(text.find(dir.string()) == std::string::npos);  // paths inside the folder are relative
  const Dataset back = Dataset::load(dir);
  CHECK(back.name == d.name);
  CHECK(back.fps == d.fps);
  CHECK(back.frames == 7);
  CHECK(back.first_frame == 3);
  CHECK(back.volume_min == d.volume_min);
  CHECK(back.volume_max == d.volume_max);  // exactly: the shortest round-trip form
  CHECK(back.voxel_size == 0.015);
  REQUIRE(back.cameras.size() == 2);
  CHECK(back.cameras[0].camera.name == "left \"cam\"");
  CHECK(back.cameras[1].images == d.cameras[1].images);
  CHECK(!back.cameras[0].images);
  CHECK(back.cameras[1].background.size() == 1);
  CHECK(back.cameras[1].size_given);
  const Eigen::Vector3d p(0.3, -0.2, 1.1);
  for (int k = 0; k < 2; ++k)
    CHECK((back.cameras[std::size_t(k)].camera.project(p) - d.cameras[std::size_t(k)].camera.project(p)).norm() < 1e-9);
  REQUIRE(back.occluders.size() == 1);
  CHECK(back.occluders[0].unit_scale == 0.5);
  CHECK(std::filesystem::equivalent(*back.initial_pose, dir / "init.csv"));
}

TEST_CASE("bodytrack's folder, saved as a dataset.toml, reads back as the same cameras") {
  const std::filesystem::path rel = "bodytrack-sequenceB/sequenceB_1";
  if (!test::have_data(rel / "CALIB" / "Camera1.cal")) return;
  const Dataset bt = Dataset::load(test::data_dir() / rel);
  const auto dir = test::scratch_dir("dataset-save-bodytrack");
  Dataset copy = bt;
  // Its file patterns are relative to its own folder: point them there from the new one.
  for (auto& c : copy.cameras) {
    c.images = (bt.dir / *c.images).string();
    if (c.masks) c.masks = (bt.dir / *c.masks).string();
  }
  copy.save(dir);
  const Dataset back = Dataset::load(dir);
  REQUIRE(back.cameras.size() == bt.cameras.size());
  for (std::size_t k = 0; k < bt.cameras.size(); ++k) {
    CHECK(back.cameras[k].camera.width == 640);
    const Eigen::Vector3d p(0.1, 0.4, 1.0);
    CHECK((back.cameras[k].camera.project(p) - bt.cameras[k].camera.project(p)).norm() < 1e-9);
    CHECK(std::filesystem::equivalent(back.image_path(int(k), 0), bt.image_path(int(k), 0)));
  }
}
