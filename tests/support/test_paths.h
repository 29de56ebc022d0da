// Where tests find the real data (../shared/data, read in place) and the build's artefacts.
#pragma once

#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>

namespace mocap::test {

/// True in the sanitizer build (ASan + UBSan run code 5 to 20 times slower): tests that repeat a
/// check over many inputs, frames or seeds use fewer there. Every code path still runs; the
/// Release suite runs them all at full size.
#ifdef MOCAP_TEST_SANITIZED
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif

inline std::filesystem::path data_dir() { return MOCAP_TEST_DATA_DIR; }
inline std::filesystem::path config_dir() { return MOCAP_TEST_CONFIG_DIR; }
inline std::filesystem::path plugin_dir() { return MOCAP_TEST_PLUGIN_DIR; }
inline std::filesystem::path bad_plugin_dir() { return MOCAP_TEST_BAD_PLUGIN_DIR; }
inline std::filesystem::path bin_dir() { return MOCAP_TEST_BIN_DIR; }

/// True if `rel` exists under the shared data folder; otherwise says the test is skipped.
inline bool have_data(const std::filesystem::path& rel) {
  if (std::filesystem::exists(data_dir() / rel)) return true;
  std::printf("SKIPPED: %s not found under %s (the shared data folder is absent)\n", rel.string().c_str(),
              data_dir().string().c_str());
  return false;
}

/// A fresh scratch folder for one test.
inline std::filesystem::path scratch_dir(const std::string& name) {
  // In the build tree (tests/scratch), never in the source tree or a shared /tmp.
  auto d = std::filesystem::path(MOCAP_TEST_SCRATCH_DIR) / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

}  // namespace mocap::test
