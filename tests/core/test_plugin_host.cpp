// The plugin host: loading by config name, static registration, and refusing broken plugins
// with a message that names the file and the reason, without crashing.
#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/error.h"
#include "mocap/evaluator.h"
#include "mocap/log.h"
#include "mocap/plugin_loader.h"
#include "support/test_paths.h"

#include <doctest/doctest.h>

#include <fstream>

using namespace mocap;

namespace {

struct Setup {
  BodyModel body = BodyModel::load(test::config_dir() / "body" / "default.toml");
  Config options = Config::parse("type = \"hold\"\nscore = false\n", "run.toml [filter]");
  StderrLogger log{LogLevel::Warn};
  FilterSetup get(std::uint64_t seed = 1) {
    FilterSetup s;
    s.body = &body;
    s.shbm = &body.shbm();
    s.options = &options;
    s.seed = seed;
    s.log = &log;
    return s;
  }
};

std::string bad(const char* name) { return (test::bad_plugin_dir() / name).string(); }

}  // namespace

TEST_CASE("a plugin is loaded from its .so by the name a run config gives") {
  Setup s;
  const Config run = Config::parse("[filter]\ntype = \"hold\"\nscore = false\n", "run.toml");
  const Config f = run.table("filter");
  PluginLoader loader({test::plugin_dir()});
  // The statically registered copy is found first; ask for the file explicitly as well.
  for (const std::string& which : {f.require<std::string>("type"), (test::plugin_dir() / "hold.so").string()}) {
    auto filter = loader.create(which, s.get());
    CHECK(filter->name() == "hold");
    const Eigen::VectorXd q = s.body.standing_pose();
    filter->reset(q);
    const Estimate e = filter->step(FrameContext{0, nullptr});
    CHECK(e.pose == q);
  }
  CHECK(loader.create((test::plugin_dir() / "hold.so").string(), s.get())->origin().find("hold.so") !=
        std::string::npos);
}

TEST_CASE("the statically registered in-tree plugin needs no dlopen") {
  Setup s;
  PluginLoader loader(std::vector<std::filesystem::path>{});  // no folders at all
  auto filter = loader.create("hold", s.get());
  CHECK(filter->origin() == "built-in");
}

TEST_CASE("refusals name the file and the reason") {
  Setup s;
  PluginLoader loader({test::bad_plugin_dir()});
  CHECK_THROWS_WITH_AS(loader.create("nonexistent", s.get()),
                       doctest::Contains("filter plugin 'nonexistent' not found: no nonexistent.so in"), Error);
  CHECK_THROWS_WITH_AS(loader.create(bad("missing.so"), s.get()),
                       doctest::Contains("missing.so: plugin file not found"), Error);
  CHECK_THROWS_WITH_AS(loader.create(bad("not_a_library.so"), s.get()),
                       doctest::Contains("not_a_library.so: cannot load the plugin:"), Error);
  CHECK_THROWS_WITH_AS(loader.create(bad("no_entry.so"), s.get()),
                       doctest::Contains("no_entry.so: not a mocap plugin: no entry point mocap_plugin_entry()"),
                       Error);
  CHECK_THROWS_WITH_AS(loader.create(bad("bad_abi.so"), s.get()),
                       doctest::Contains("bad_abi.so: plugin ABI version 999 but this mocap speaks version 4"), Error);
  CHECK_THROWS_WITH_AS(loader.create(bad("wrong_kind.so"), s.get()),
                       doctest::Contains("wrong_kind.so: plugin is of kind 7, not a filter plugin"), Error);
  CHECK_THROWS_WITH_AS(loader.create(bad("wrong_build.so"), s.get()),
                       doctest::Contains("wrong_build.so: plugin was built for 'mocap 0.0.1; gcc 4; libstdc++ 4'"),
                       Error);
  // Found by name, but the file holds another plugin.
  std::filesystem::path renamed = test::scratch_dir("renamed-plugin") / "spf.so";
  std::filesystem::copy_file(test::plugin_dir() / "hold.so", renamed);
  PluginLoader other({renamed.parent_path()});
  CHECK_THROWS_WITH_AS(other.create("spf", s.get()), doctest::Contains("holds plugin 'hold', not 'spf'"), Error);
}

TEST_CASE("exceptions inside a plugin come back as errors, not crashes") {
  Setup s;
  PluginLoader loader({test::bad_plugin_dir()});
  CHECK_THROWS_WITH_AS(loader.create(bad("throws_on_create.so"), s.get(666)),
                       doctest::Contains("throws_on_create.so): refusing seed 666"), Error);
  auto f = loader.create(bad("throws_on_create.so"), s.get(1));
  f->reset(s.body.zero_pose());
  CHECK_THROWS_WITH_AS(f->step(FrameContext{3, nullptr}), doctest::Contains("frame 3: step failed on purpose"), Error);
  // An incomplete setup is refused before the plugin sees it.
  FilterSetup incomplete;
  CHECK_THROWS_WITH_AS(loader.create(bad("throws_on_create.so"), incomplete),
                       doctest::Contains("incomplete filter setup"), Error);
}

TEST_CASE("listing shows usable and unusable plugins") {
  PluginLoader loader({test::plugin_dir(), test::bad_plugin_dir()});
  bool hold = false, bad_abi = false;
  for (const auto& p : loader.list()) {
    if (p.name == "hold" && p.origin != "built-in") hold = true;
    if (p.name == "bad_abi") bad_abi = p.description.find("unusable") != std::string::npos;
  }
  CHECK(hold);
  CHECK(bad_abi);
}
