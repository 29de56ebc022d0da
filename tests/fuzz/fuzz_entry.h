// One entry point per parser a user feeds. Built two ways: with libFuzzer (MOCAP_FUZZ_MAIN,
// the fuzz preset: scripts/fuzz.sh), where it is LLVMFuzzerTestOneInput; and into the test
// suite, where test_fuzz_regressions replays the saved inputs through fuzz_<name>().
//
// A harness may let mocap::Error through (the parser refused the input, as it must) but nothing
// else: any other exception, a crash, a hang or a sanitizer report is a bug.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#ifdef MOCAP_FUZZ_MAIN
#define MOCAP_FUZZ_TARGET(name) extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
#else
#define MOCAP_FUZZ_TARGET(name) int fuzz_##name(const std::uint8_t* data, std::size_t size)
#endif

namespace mocap::fuzz {

inline std::string text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// A scratch folder of this process (the parsers that read files read them from here).
std::filesystem::path scratch();
/// Writes the input to scratch()/name and returns the path.
std::filesystem::path write(const std::string& name, const std::uint8_t* data, std::size_t size);
/// The shipped configs (configs/ of the source tree).
std::filesystem::path config_dir();

}  // namespace mocap::fuzz
