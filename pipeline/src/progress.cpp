#include "mocap/pipeline/progress.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include <unistd.h>

namespace mocap::pipeline {

namespace {
using Clock = std::chrono::steady_clock;
constexpr int kBarWidth = 24;
}  // namespace

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const auto t = static_cast<long long>(std::llround(s));
  if (t >= 3600) return fmt::format("{}:{:02d}:{:02d}", t / 3600, (t / 60) % 60, t % 60);
  return fmt::format("{}:{:02d}", t / 60, t % 60);
}

Progress::Style Progress::style_for(std::FILE* out) {
  if (const char* v = std::getenv("MOCAP_PROGRESS")) {
    const std::string_view s(v);
    if (s == "off") return Style::Off;
    if (s == "lines") return Style::Lines;
    if (s == "bar") return Style::Bar;
  }
  return ::isatty(::fileno(out)) ? Style::Bar : Style::Lines;
}

Progress::Progress(std::string label, std::int64_t total, std::string unit, std::FILE* out)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(std::max<std::int64_t>(total, 0)),
      out_(out),
      style_(style_for(out)),
      start_(Clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { finish(); }

double Progress::elapsed() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

double Progress::rate() const { return double(done_) / std::max(elapsed(), 1e-9); }

std::string Progress::line(std::int64_t done, std::string_view note, bool bar) const {
  const double t = elapsed();
  const double r = double(done) / std::max(t, 1e-9);
  std::string s = fmt::format("{:<8}", label_);
  if (bar && total_ > 0) {
    const int filled = int(double(kBarWidth) * double(done) / double(total_));
    s += fmt::format(" [{}{}]", std::string(std::size_t(filled), '#'),
                     std::string(std::size_t(kBarWidth - filled), '.'));
  }
  s += total_ > 0 ? fmt::format(" {}/{}", done, total_) : fmt::format(" {}", done);
  if (done > 0) s += fmt::format("  {:.1f} {}/s", r, unit_);
  if (done >= total_ && total_ > 0) s += fmt::format("  in {}", format_duration(t));
  else if (done > 0 && total_ > 0) s += fmt::format("  ETA {}", format_duration(double(total_ - done) / r));
  if (!note.empty()) s += fmt::format("  {}", note);
  return s;
}

void Progress::update(std::int64_t done, std::string_view note) {
  if (finished_ || style_ == Style::Off) {
    done_ = done;
    return;
  }
  done_ = done;
  const auto now = Clock::now();
  const double since_draw = std::chrono::duration<double>(now - last_draw_).count();
  const bool last = total_ > 0 && done >= total_;
  if (style_ == Style::Bar) {
    if (!last && drawn_ && since_draw < 0.1) return;
    // Redrawn in place; the trailing spaces clear what a longer previous line left.
    std::fprintf(out_, "\r%s\x1b[K", line(done, note, true).c_str());
    std::fflush(out_);
  } else {
    const int tenth = total_ > 0 ? int(10 * done / total_) : 0;
    if (done == printed_done_ || (!last && (tenth <= last_tenth_ || since_draw < 2.0))) return;
    printed_done_ = done;
    last_tenth_ = tenth;
    std::fprintf(out_, "%s\n", line(done, note, false).c_str());
    std::fflush(out_);
  }
  drawn_ = true;
  last_draw_ = now;
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (style_ == Style::Bar && drawn_) {
    std::fprintf(out_, "\n");
    std::fflush(out_);
  }
}

}  // namespace mocap::pipeline
