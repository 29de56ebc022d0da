#include "mocap/log.h"

#include <cstdio>
#include <mutex>

namespace mocap {

void StderrLogger::write(LogLevel level, std::string_view message) {
  if (level < min_) return;
  static std::mutex mutex;  // keeps lines from different threads whole
  const char* tag = level == LogLevel::Error ? "error: " : level == LogLevel::Warn ? "warning: " : "";
  std::lock_guard lock(mutex);
  std::fprintf(stderr, "mocap: %s%.*s\n", tag, int(message.size()), message.data());
}

}  // namespace mocap
