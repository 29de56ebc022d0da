// Typed configuration access: every bad key or value is an error naming file, line and key.
#include "mocap/config.h"
#include "mocap/error.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>

#include <fstream>

using mocap::Config;

TEST_CASE("typed access with defaults") {
  const Config c = Config::parse("a = 3\nb = 2.5\nname = \"x\"\nv = [1, 2, 3]\n[sub]\nflag = true\n", "t.toml");
  CHECK(c.get<int>("a", 0) == 3);
  CHECK(c.get<double>("a", 0.0) == 3.0);  // integers read as numbers
  CHECK(c.get<double>("b", 0.0) == 2.5);
  CHECK(c.get<std::string>("name", "") == "x");
  CHECK(c.get<Eigen::Vector3d>("v", Eigen::Vector3d::Zero()).z() == 3);
  CHECK(c.get<int>("missing", 42) == 42);
  CHECK(c.table("sub").get<bool>("flag", false));
  CHECK_NOTHROW(c.check_unused());
}

TEST_CASE("an unknown (misspelt) key is an error naming file, line and key") {
  const Config c = Config::parse("[filter]\ntype = \"spf\"\nparticels = 100\n", "run.toml");
  const Config f = c.table("filter");
  CHECK(f.get<std::string>("type", "") == "spf");
  CHECK(f.get<int>("particles", 1000) == 1000);
  CHECK_THROWS_WITH_AS(c.check_unused(), "run.toml:3:1: unknown key 'filter.particels'", mocap::Error);
  // A whole table nobody reads is reported too.
  const Config d = Config::parse("[fliter]\ntype = \"spf\"\n", "run.toml");
  CHECK_THROWS_WITH_AS(d.check_unused(), doctest::Contains("run.toml:1:2: unknown key 'fliter'"), mocap::Error);
}

TEST_CASE("a wrong type is an error naming file, line and key") {
  const Config c = Config::parse("[filter]\nparticles = \"many\"\n", "run.toml");
  CHECK_THROWS_WITH_AS(c.table("filter").get<int>("particles", 1),
                       "run.toml:2:13: key 'filter.particles': expected an integer, got a string", mocap::Error);
  CHECK_THROWS_WITH_AS(Config::parse("v = [1, \"a\"]", "x.toml").get<std::vector<double>>("v", {}),
                       doctest::Contains("x.toml:1:5: key 'v': expected an array of numbers"), mocap::Error);
  CHECK_THROWS_AS(Config::parse("t = 3", "x.toml").table("t"), mocap::Error);
}

TEST_CASE("an out-of-range value is an error naming file, line, key and range") {
  const Config c = Config::parse("\n[filter]\nalpha = 1.5\nparticles = 0\n", "run.toml");
  CHECK_THROWS_WITH_AS(c.table("filter").get_in_range("alpha", 0.5, 0.0, 1.0),
                       "run.toml:3:9: key 'filter.alpha': value 1.5 is out of range [0, 1]", mocap::Error);
  CHECK_THROWS_WITH_AS(c.table("filter").get_in_range("particles", std::int64_t(10), 1, 100000),
                       doctest::Contains("run.toml:4:13: key 'filter.particles': value 0 is out of range"),
                       mocap::Error);
  CHECK_THROWS_WITH_AS(Config::parse("x = nan", "n.toml").get<double>("x", 0.0), doctest::Contains("not a finite"),
                       mocap::Error);
  CHECK_THROWS_WITH_AS(Config::parse("mode = \"fast\"", "m.toml").get_choice("mode", "eq8", {"eq8", "bidirectional"}),
                       doctest::Contains("'fast' is not one of: eq8, bidirectional"), mocap::Error);
}

TEST_CASE("syntax errors, missing files, required keys") {
  CHECK_THROWS_WITH_AS(Config::parse("a = [1, 2\n", "broken.toml"), doctest::Contains("broken.toml:"), mocap::Error);
  CHECK_THROWS_WITH_AS(Config::load("/no/such/run.toml"), doctest::Contains("/no/such/run.toml: cannot open"),
                       mocap::Error);
  CHECK_THROWS_WITH_AS(Config::parse("[filter]\n", "r.toml").table("filter").require<std::string>("type"),
                       doctest::Contains("key 'filter.type': is required"), mocap::Error);
}

TEST_CASE("paths are resolved against the config file's folder") {
  const auto dir = mocap::test::scratch_dir("config-paths");
  std::ofstream(dir / "run.toml") << "[body]\nfile = \"bodies/b.toml\"\n";
  const Config c = Config::load(dir / "run.toml");
  CHECK(c.table("body").get_path("file", {}) == dir / "bodies" / "b.toml");
}
