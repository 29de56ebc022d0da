// A small logger interface; the core's one crosses the plugin boundary in FilterSetup.
#pragma once

#include <string_view>

namespace mocap {

enum class LogLevel { Debug = 0, Info = 1, Warn = 2, Error = 3 };

class Logger {
 public:
  virtual ~Logger() = default;
  virtual void write(LogLevel level, std::string_view message) = 0;
  void debug(std::string_view m) { write(LogLevel::Debug, m); }
  void info(std::string_view m) { write(LogLevel::Info, m); }
  void warn(std::string_view m) { write(LogLevel::Warn, m); }
  void error(std::string_view m) { write(LogLevel::Error, m); }
};

/// Writes "mocap: warning: ..." lines to stderr, dropping those below `min_level`.
class StderrLogger final : public Logger {
 public:
  explicit StderrLogger(LogLevel min_level = LogLevel::Info) : min_(min_level) {}
  void write(LogLevel level, std::string_view message) override;
  void set_level(LogLevel l) { min_ = l; }

 private:
  LogLevel min_;
};

}  // namespace mocap
