#include "fuzz_entry.h"

#include <fstream>
#include <unistd.h>

namespace mocap::fuzz {

std::filesystem::path scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("mocap-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

std::filesystem::path write(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const auto p = scratch() / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return p;
}

std::filesystem::path config_dir() { return MOCAP_FUZZ_CONFIG_DIR; }

}  // namespace mocap::fuzz
