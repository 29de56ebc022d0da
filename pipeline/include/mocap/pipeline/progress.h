// Progress of a long step, as a person reads it: on a terminal a bar redrawn in place with
// the rate and the time left; piped into a file or another program, plain lines (one every
// 10% and at the end, never more often than every 2 s), with no carriage returns.
//
//   frames  [###########.........]  22/40  52.1 frames/s  ETA 0:01
//
// MOCAP_PROGRESS=bar|lines|off overrides the choice made by isatty().
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace mocap::pipeline {

class Progress {
 public:
  enum class Style { Bar, Lines, Off };

  /// `label` names the step ("render", "frames", "runs"), `total` its units, `unit` what one
  /// is ("frames"), for the rate.
  Progress(std::string label, std::int64_t total, std::string unit, std::FILE* out = stderr);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// `done` units are finished; `note` is appended to the line (a warning, a figure).
  void update(std::int64_t done, std::string_view note = {});
  /// Ends the bar (a newline on a terminal). Idempotent; the destructor calls it.
  void finish();

  /// Units per second since the start.
  double rate() const;
  double elapsed() const;
  Style style() const { return style_; }

  /// The style isatty() and MOCAP_PROGRESS choose for `out`.
  static Style style_for(std::FILE* out);

 private:
  std::string line(std::int64_t done, std::string_view note, bool bar) const;

  std::string label_, unit_;
  std::int64_t total_, done_ = 0, printed_done_ = -1;
  std::FILE* out_;
  Style style_;
  std::chrono::steady_clock::time_point start_, last_draw_;
  int last_tenth_ = 0;
  bool drawn_ = false, finished_ = false;
};

/// "1:05" or "1:02:05".
std::string format_duration(double seconds);

}  // namespace mocap::pipeline
