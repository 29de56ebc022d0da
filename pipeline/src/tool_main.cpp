#include "mocap/pipeline/tool_main.h"

#include "mocap/error.h"

#include <fmt/format.h>

#include <dlfcn.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <exception>
#include <new>
#include <vector>

namespace mocap::pipeline {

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
  // Installed: <prefix>/share/mocap/configs, found from this library (<prefix>/lib/...) or from
  // the running program (<prefix>/bin/...), so a third party's program linking mocap finds it too.
  std::vector<std::filesystem::path> roots;
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&config_dir), &info) != 0 && info.dli_fname)
    roots.push_back(std::filesystem::path(info.dli_fname).parent_path().parent_path());
  std::array<char, 4096> buf{};
  if (const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1); n > 0)
    roots.push_back(std::filesystem::path(std::string(buf.data(), std::size_t(n))).parent_path().parent_path());
  for (const auto& r : roots) {
    const auto installed = r / "share" / "mocap" / "configs";
    if (std::filesystem::exists(installed / "body" / "default.toml")) return installed;
  }
  std::filesystem::path src(MOCAP_SOURCE_CONFIG_DIR);
  if (std::filesystem::exists(src / "body" / "default.toml")) return src;
  return MOCAP_INSTALL_CONFIG_DIR;
}

}  // namespace mocap::pipeline
