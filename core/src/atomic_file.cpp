#include "mocap/atomic_file.h"

#include "mocap/error.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <system_error>

namespace mocap {

void write_atomically(const std::filesystem::path& target,
                      const std::function<void(const std::filesystem::path& tmp)>& write) {
  std::filesystem::path tmp = target;
  tmp += fmt::format(".tmp.{}", ::getpid());
  try {
    write(tmp);
    std::error_code ec;
    std::filesystem::rename(tmp, target, ec);
    if (ec) throw Error(fmt::format("{}: cannot move the finished file into place: {}", target.string(), ec.message()));
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw;
  }
}

void write_text_atomically(const std::filesystem::path& target, std::string_view contents) {
  write_atomically(target, [&](const std::filesystem::path& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw Error(fmt::format("{}: cannot create the file: {}", target.string(), std::strerror(errno)));
    const bool ok = std::fwrite(contents.data(), 1, contents.size(), f) == contents.size();
    const int err = errno;
    const bool flushed = std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
    const bool closed = std::fclose(f) == 0;
    if (!ok || !flushed || !closed)
      throw Error(fmt::format("{}: write failed: {}", target.string(), std::strerror(ok ? errno : err)));
  });
}

}  // namespace mocap
