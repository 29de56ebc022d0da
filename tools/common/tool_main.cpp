#include "common/tool_main.h"

#include "mocap/error.h"

#include <fmt/format.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <exception>
#include <new>

namespace mocap::tools {

int guarded_main(const char* tool, const std::function<int()>& body) {
  try {
    return body();
  } catch (const mocap::Error& e) {
    std::fprintf(stderr, "%s: error: %s\n", tool, e.what());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: error: out of memory\n", tool);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: internal error: %s\n", tool, e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: internal error: unknown exception\n", tool);
  }
  return kBadInput;
}

std::filesystem::path config_dir() {
  std::array<char, 4096> buf{};
  const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  if (n > 0) {
    std::filesystem::path exe(std::string(buf.data(), std::size_t(n)));
    auto installed = exe.parent_path().parent_path() / "share" / "mocap" / "configs";
    if (std::filesystem::exists(installed / "body" / "default.toml")) return installed;
  }
  std::filesystem::path src(MOCAP_SOURCE_CONFIG_DIR);
  if (std::filesystem::exists(src / "body" / "default.toml")) return src;
  return MOCAP_INSTALL_CONFIG_DIR;
}

}  // namespace mocap::tools
