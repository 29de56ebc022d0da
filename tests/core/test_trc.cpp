// TRC: the real OpenSim file read as OpenSim lays it out, and mocap's joints.trc read back.
#include "mocap/dataset.h"
#include "mocap/error.h"
#include "mocap/trc.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>

#include <fstream>
#include <sstream>

using namespace mocap;

TEST_CASE("the real OpenSim walk: 151 frames of 41 markers at 60 Hz, in mm") {
  const std::filesystem::path rel = "mocap/opensim/subject01_walk1.trc";
  if (!test::have_data(rel)) return;
  const TrcData d = read_trc(test::data_dir() / rel);
  CHECK(d.data_rate == doctest::Approx(60.0));
  CHECK(d.units == "mm");
  CHECK(d.markers.size() == 41);
  CHECK(d.frames() == 151);
  CHECK(d.markers.front() == "R.ASIS");
  CHECK(d.marker_index("L.ASIS") == 1);
  CHECK(d.frame_numbers.front() == 1);
  CHECK(d.times[1] == doctest::Approx(0.017));
  // Frame 1's first values, as the file prints them.
  CHECK(d.at(0, 0).x() == doctest::Approx(617.24762));
  CHECK(d.at(0, 0).y() == doctest::Approx(1055.27502));
  CHECK(d.at(0, 1).z() == doctest::Approx(-88.90979));
  // Y is up in OpenSim: the pelvis markers are about a metre above the floor.
  CHECK(d.at(0, d.marker_index("V.Sacral")).y() > 900);
}

TEST_CASE("joints.trc written by mocap reads back to joints.csv's positions, y up, in mm") {
  std::vector<JointPositions> joints(3);
  for (std::size_t f = 0; f < joints.size(); ++f)
    for (std::size_t j = 0; j < 15; ++j)
      joints[f][j] = Eigen::Vector3d(0.1 * double(j) - 0.7, 0.01 * double(f) + 0.2, 0.06 * double(j) + 0.05);
  const auto dir = test::scratch_dir("trc");
  write_joints_trc(dir / "joints.trc", joints, 25.0);
  write_joints_csv(dir / "joints.csv", joints);
  const TrcData d = read_trc(dir / "joints.trc");
  const auto csv = read_joints_csv(dir / "joints.csv", 3);
  CHECK(d.frames() == 3);
  CHECK(d.data_rate == doctest::Approx(25.0));
  CHECK(d.units == "mm");
  REQUIRE(d.markers.size() == 15);
  for (std::size_t j = 0; j < 15; ++j) CHECK(d.markers[j] == std::string(kJointNames[j]));
  CHECK(d.times[2] == doctest::Approx(0.08));
  for (int f = 0; f < 3; ++f)
    for (int j = 0; j < 15; ++j) {
      const Eigen::Vector3d y_up = d.at(f, j) / 1000.0;
      const Eigen::Vector3d z_up(y_up.x(), -y_up.z(), y_up.y());
      CHECK((z_up - csv[std::size_t(f)][std::size_t(j)]).norm() < 1e-6);
    }
}

TEST_CASE("bad TRC files are refused with the file and line") {
  const std::string good =
      "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "30\t30\t2\t1\tmm\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n1\t0\t1\t2\t3\n2\t0.033\t1\t2\t3\n";
  CHECK(parse_trc(good, "x.trc").frames() == 2);
  CHECK_THROWS_WITH_AS(parse_trc("hello\n", "x.trc"), doctest::Contains("not a TRC file"), Error);
  std::string cut = good.substr(0, good.rfind("2\t0.033"));
  CHECK_THROWS_WITH_AS(parse_trc(cut, "x.trc"), doctest::Contains("truncated"), Error);
  std::string bad = good;
  bad.replace(bad.rfind("\t3\n"), 3, "\tz\n");
  CHECK_THROWS_WITH_AS(parse_trc(bad, "x.trc"), doctest::Contains("x.trc:8: coordinate 'z' is not a number"), Error);
  std::string names = good;
  names.replace(names.find("NumMarkers\tUnits\n30\t30\t2\t1"), 26, "NumMarkers\tUnits\n30\t30\t2\t2");
  CHECK_THROWS_WITH_AS(parse_trc(names, "x.trc"), doctest::Contains("marker names"), Error);
}
