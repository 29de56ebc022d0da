#include "mocap/pipeline/eval.h"

#include "mocap/pipeline/progress.h"

#include "mocap/pipeline/outputs.h"
#include "mocap/pipeline/run_metrics.h"
#include "mocap/atomic_file.h"
#include "mocap/config.h"
#include "mocap/dataset.h"
#include "mocap/error.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <spawn.h>
#include <sstream>
#include <sys/wait.h>
#include <thread>
#include <fcntl.h>

extern char** environ;

namespace mocap::pipeline {

namespace {
double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}
}  // namespace

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string slug(const std::string& s) {
  std::string out;
  for (const char c : s) out += std::isalnum(static_cast<unsigned char>(c)) ? char(std::tolower(c)) : '-';
  return out;
}

struct MeanSd {
  double mean = 0, sd = 0;
};
MeanSd mean_sd(const std::vector<double>& v) {
  MeanSd r;
  if (v.empty()) return r;
  for (const double x : v) r.mean += x / double(v.size());
  for (const double x : v) r.sd += (x - r.mean) * (x - r.mean) / double(v.size());
  r.sd = std::sqrt(r.sd);
  return r;
}

std::string last_error_line(const std::filesystem::path& log) {
  std::istringstream in(slurp(log));
  std::string line, last;
  while (std::getline(in, line)) {
    if (line.find("error") != std::string::npos) last = line;
  }
  return last;
}

const cv::Scalar kColours[] = {{40, 40, 200},  {200, 120, 30}, {40, 160, 40},
                               {160, 40, 160}, {30, 160, 200}, {90, 90, 90}};

// Lines of ys against xs (log x when asked: a sweep over decades); each point of line k may
// carry a label (labels[k][i], e.g. its frames per second).
void plot_lines(const std::filesystem::path& file, const std::string& title, const std::string& unit,
                const std::vector<std::string>& names, const std::vector<std::vector<double>>& ys,
                const std::vector<double>& xs, const std::string& xlabel, bool log_x = false,
                const std::vector<std::vector<std::string>>* labels = nullptr) {
  const int W = 900, H = 500, L = 70, R = 20, T = 40, B = 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double lo = 0, hi = 1;
  for (const auto& y : ys)
    for (const double v : y) hi = std::max(hi, v);
  hi *= 1.1;
  double xlo = xs.empty() ? 0 : *std::min_element(xs.begin(), xs.end()),
         xhi = xs.empty() ? 1 : *std::max_element(xs.begin(), xs.end());
  log_x = log_x && xlo > 0;
  auto xmap = [&](double x) { return log_x ? std::log(x) : x; };
  if (xhi <= xlo) xhi = xlo + 1;
  const cv::Rect box(L, T, W - L - R, H - T - B);
  cv::rectangle(img, box, {0, 0, 0}, 1);
  const double step = std::pow(10.0, std::floor(std::log10(hi / 2)));
  for (double t = 0; t <= hi; t += step * (hi / step > 8 ? 2 : 1)) {
    const int y = box.y + box.height - int((t - lo) / (hi - lo) * box.height);
    cv::line(img, {box.x, y}, {box.x + box.width, y}, {225, 225, 225}, 1);
    cv::putText(img, fmt::format("{:g}", t), {5, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {80, 80, 80}, 1, cv::LINE_AA);
  }
  // With labels, the points keep clear of the frame so that their labels fit inside it.
  const int inset_l = labels ? 30 : 0, inset_r = labels ? 70 : 0;
  auto px = [&](double x) {
    return box.x + inset_l + int((xmap(x) - xmap(xlo)) / (xmap(xhi) - xmap(xlo)) * (box.width - inset_l - inset_r));
  };
  if (log_x)  // a tick at each swept value
    for (const double x : xs) {
      cv::line(img, {px(x), box.y + box.height}, {px(x), box.y + box.height + 5}, {0, 0, 0}, 1);
      cv::putText(img, fmt::format("{:g}", x), {px(x) - 12, box.y + box.height + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                  {80, 80, 80}, 1, cv::LINE_AA);
    }
  cv::putText(img, title, {L, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, unit, {5, T - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, fmt::format("{} ({:g} to {:g}{})", xlabel, xlo, xhi, log_x ? ", log scale" : ""), {L, H - 30},
              cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  for (std::size_t k = 0; k < ys.size(); ++k) {
    const cv::Scalar col = kColours[k % 6];
    auto pt = [&](std::size_t i) {
      const double y = (ys[k][i] - lo) / (hi - lo);
      return cv::Point(px(xs[i]), box.y + box.height - int(y * box.height));
    };
    const std::size_t n = std::min(ys[k].size(), xs.size());
    for (std::size_t i = 1; i < n; ++i) cv::line(img, pt(i - 1), pt(i), col, 2, cv::LINE_AA);
    if (n == 1 || labels)
      for (std::size_t i = 0; i < n; ++i) cv::circle(img, pt(i), 4, col, cv::FILLED);
    if (labels && k < labels->size())
      for (std::size_t i = 0; i < n && i < (*labels)[k].size(); ++i)
        cv::putText(img, (*labels)[k][i], pt(i) + cv::Point(7, -6 + 14 * int(k)), cv::FONT_HERSHEY_SIMPLEX, 0.4, col, 1,
                    cv::LINE_AA);
  }
  // The legend: the names side by side, each as wide as its text, smaller when they would not fit.
  double scale = 0.5;
  auto legend_width = [&](double sc) {
    int w = 0;
    for (const auto& n : names) w += cv::getTextSize(n, cv::FONT_HERSHEY_SIMPLEX, sc, 2, nullptr).width + 24;
    return w;
  };
  while (scale > 0.3 && L + 10 + legend_width(scale) > W - R) scale -= 0.05;
  int x = L + 10;
  for (std::size_t k = 0; k < ys.size() && k < names.size(); ++k) {
    cv::putText(img, names[k], {x, H - 10}, cv::FONT_HERSHEY_SIMPLEX, scale, kColours[k % 6], 2, cv::LINE_AA);
    x += cv::getTextSize(names[k], cv::FONT_HERSHEY_SIMPLEX, scale, 2, nullptr).width + 24;
  }
  write_png(file, img);
}

std::string paper(const std::optional<double>& v) { return v ? fmt::format("{:.2f}", *v) : "-"; }

}  // namespace

Suite Suite::load(const std::filesystem::path& file) {
  const Config c = Config::load(file);
  Suite s;
  s.file = file;
  s.name = c.get<std::string>("name", file.stem().string());
  for (const double v : c.get<std::vector<double>>("seeds", {1.0})) {
    if (!(v >= 0 && v == std::floor(v) && v < 9e15)) c.fail("seeds", "seeds must be whole numbers >= 0");
    s.seeds.push_back(std::uint64_t(v));
  }
  if (s.seeds.empty()) c.fail("seeds", "give at least one seed");
  s.frames = int(c.get_in_range("frames", std::int64_t(0), 0, 10'000'000));
  s.parallel = int(c.get_in_range("parallel", std::int64_t(0), 0, 1024));
  s.threads = int(c.get_in_range("threads", std::int64_t(1), 1, 1024));
  for (const Config& d : c.tables("dataset")) {
    SuiteDataset sd;
    sd.path = d.require_path("path");
    sd.name = d.get<std::string>("name", sd.path.filename().string());
    if (!std::filesystem::exists(sd.path / "dataset.toml"))
      d.fail("path", fmt::format("'{}' is not a dataset folder (no dataset.toml; make it with the suite's script)",
                                 sd.path.string()));
    s.datasets.push_back(sd);
  }
  for (const Config& t : c.tables("tracker")) {
    SuiteTracker st;
    st.name = t.require<std::string>("name");
    st.config = t.require_path("config");
    if (!std::filesystem::exists(st.config))
      t.fail("config", fmt::format("run config '{}' not found", st.config.string()));
    if (t.has("paper_mu")) st.paper_mu = t.get_in_range("paper_mu", 0.0, 0.0, 1e6);
    if (t.has("paper_mu_theta")) st.paper_mu_theta = t.get_in_range("paper_mu_theta", 0.0, 0.0, 1e6);
    st.set = t.get<std::vector<std::string>>("set", {});
    for (const auto& kv : st.set) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos || kv.substr(0, eq).find('.') == std::string::npos)
        t.fail("set", fmt::format("'{}' is not section.key=value (e.g. \"filter.motion='velocity'\")", kv));
    }
    for (const auto& o : s.trackers)
      if (slug(o.name) == slug(st.name)) t.fail("name", fmt::format("tracker '{}' is named twice", st.name));
    if (t.has("sweep")) {
      // A parameter sweep: one tracker per value, named "<name> <key>=<value>".
      const Config sw = t.table("sweep");
      const std::string key = sw.require<std::string>("key");
      if (key.find('.') == std::string::npos) sw.fail("key", "give the key with its section, e.g. \"filter.alpha\"");
      const auto values = sw.require<std::vector<double>>("values");
      if (values.size() < 2) sw.fail("values", "a sweep needs at least two values");
      for (const double v : values) {
        SuiteTracker p = st;
        p.name = fmt::format("{} {}={}", st.name, key.substr(key.rfind('.') + 1), v);
        p.sweep_group = st.name;
        p.sweep_key = key;
        p.sweep_value = v;
        s.trackers.push_back(p);
      }
      continue;
    }
    s.trackers.push_back(st);
  }
  if (s.datasets.empty()) c.fail("dataset", "a suite needs at least one [[dataset]]");
  if (s.trackers.empty()) c.fail("tracker", "a suite needs at least one [[tracker]]");
  c.check_unused();
  return s;
}

RunOutcome read_run_metrics(const std::filesystem::path& file) {
  RunOutcome m;
  if (!std::filesystem::exists(file)) {
    m.error = "no metrics.json";
    return m;
  }
  RunMetrics r;
  try {
    r = RunMetrics::read(file);
  } catch (const Error&) {
    m.error = "metrics.json is incomplete or not mocap-run's";
    return m;
  }
  if (r.interrupted) {
    m.error = "metrics.json is incomplete or the run was interrupted";
    return m;
  }
  m.frames = r.frames;
  m.mu = r.mean_joint_error_mm.value_or(NAN);
  m.sigma = r.std_joint_error_mm.value_or(NAN);
  m.mu_theta = r.mean_angle_error_deg.value_or(NAN);
  m.sigma_theta = r.std_angle_error_deg.value_or(NAN);
  m.fps = r.fps;
  m.fps_whole = r.fps_whole_run;
  m.evaluations = double(r.evaluations_per_frame);
  for (const auto& [name, v] : r.per_joint_error_mm) m.per_joint.push_back(v);
  m.per_dof = r.per_dof_error_deg;
  m.frame_error = r.frame_joint_error_mm;
  m.frame_angle_error = r.frame_angle_error_deg;
  if (!r.mean_joint_error_mm) {
    m.error = "the dataset has no ground truth";
    return m;
  }
  m.ok = true;
  return m;
}

std::vector<SuiteRun> expand(const Suite& s, const std::filesystem::path& out) {
  std::vector<SuiteRun> runs;
  for (int d = 0; d < int(s.datasets.size()); ++d)
    for (int t = 0; t < int(s.trackers.size()); ++t)
      for (const auto seed : s.seeds)
        runs.push_back({d, t, seed,
                        out / "runs" / slug(s.datasets[std::size_t(d)].name) / slug(s.trackers[std::size_t(t)].name) /
                            fmt::format("seed-{}", seed)});
  return runs;
}

SuitePlan plan_suite(const Suite& s, const EvalOptions& o) {
  SuitePlan p;
  p.runs = expand(s, o.out);
  p.results.resize(p.runs.size());
  for (std::size_t i = 0; i < p.runs.size(); ++i) {
    if (o.resume) {
      p.results[i] = read_run_metrics(p.runs[i].dir / "metrics.json");
      if (p.results[i].ok) continue;
    }
    p.todo.push_back(i);
  }
  return p;
}

int start_run(const Suite& s, const SuiteRun& r, const EvalOptions& o) {
  std::filesystem::create_directories(r.dir);
  std::filesystem::remove(r.dir / "metrics.json");
  std::vector<std::string> args = {o.mocap_run.string(),
                                   "--config",
                                   s.trackers[std::size_t(r.tracker)].config.string(),
                                   "--dataset",
                                   s.datasets[std::size_t(r.dataset)].path.string(),
                                   "--out",
                                   r.dir.string(),
                                   "--seed",
                                   std::to_string(r.seed),
                                   "--threads",
                                   std::to_string(s.threads)};
  if (s.frames > 0) args.insert(args.end(), {"--frames", std::to_string(s.frames)});
  const SuiteTracker& t = s.trackers[std::size_t(r.tracker)];
  for (const auto& kv : t.set) args.insert(args.end(), {"--set", kv});
  if (!t.sweep_key.empty()) args.insert(args.end(), {"--set", fmt::format("{}={}", t.sweep_key, t.sweep_value)});
  const auto log = r.dir / "run.log";
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw Error(fmt::format("cannot start {}: {}", args[0], std::strerror(rc)));
  return int(pid);
}

bool finish_run(int pid, const SuiteRun& r, bool block, RunOutcome& result) {
  int status = 0;
  pid_t got;
  while ((got = waitpid(pid_t(pid), &status, block ? 0 : WNOHANG)) < 0 && errno == EINTR) {
  }
  if (got == 0) return false;
  const int rc = got < 0 ? -1 : WIFEXITED(status) ? WEXITSTATUS(status) : WIFSIGNALED(status) ? -WTERMSIG(status) : -1;
  result = run_result(r, rc);
  return true;
}

RunOutcome run_result(const SuiteRun& r, int rc) {
  RunOutcome result = read_run_metrics(r.dir / "metrics.json");
  result.exit_code = rc;
  if (rc != 0) {
    result.ok = false;
    result.error = fmt::format("mocap-run exited with {}{}: {}", rc < 0 ? "signal " : "status ", std::abs(rc),
                               last_error_line(r.dir / "run.log"));
  }
  return result;
}

void print_run(const Suite& s, const SuiteRun& r, const RunOutcome& m, int done, int total, double elapsed) {
  // One plain line per finished run (a suite runs for minutes to hours: a log, not a bar),
  // with the time left estimated from the runs done so far.
  const std::string at = total > 0 ? fmt::format("{}/{}", done, total) : fmt::format("rank {}", done);
  const std::string eta = total > 0 && done > 0 && done < total
                              ? fmt::format(", ETA {}", format_duration(elapsed / done * (total - done)))
                              : "";
  fmt::print("  [{}] {} / {} / seed {}: {}{}\n", at, s.datasets[std::size_t(r.dataset)].name,
             s.trackers[std::size_t(r.tracker)].name, r.seed,
             m.ok ? fmt::format("mu {:.1f} mm, mu_theta {:.2f} deg, {:.0f} frames/s", m.mu, m.mu_theta, m.fps)
                  : "FAILED: " + m.error,
             eta);
  std::fflush(stdout);
}

int run_suite(const Suite& s, const EvalOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  SuitePlan plan = plan_suite(s, o);
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  const int parallel = s.parallel > 0 ? s.parallel : std::max(1, cores / s.threads);
  if (!o.quiet)
    fmt::print("mocap-eval: {} runs ({} datasets x {} trackers x {} seeds), {} to do, {} at a time, {} thread{} each\n",
               plan.runs.size(), s.datasets.size(), s.trackers.size(), s.seeds.size(), plan.todo.size(), parallel,
               s.threads, s.threads == 1 ? "" : "s");
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex print;
  auto worker = [&] {
    for (std::size_t k; (k = next++) < plan.todo.size();) {
      const std::size_t i = plan.todo[k];
      finish_run(start_run(s, plan.runs[i], o), plan.runs[i], true, plan.results[i]);
      const int n = ++done;
      if (!o.quiet) {
        std::lock_guard lock(print);
        print_run(s, plan.runs[i], plan.results[i], n, int(plan.todo.size()), since(t0));
      }
    }
  };
  std::vector<std::thread> pool;
  for (int w = 0; w < parallel; ++w) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  write_report(s, plan.runs, plan.results, o.out);
  int failed = 0;
  for (const auto& r : plan.results) failed += !r.ok;
  return failed;
}

void write_report(const Suite& s, const std::vector<SuiteRun>& runs, const std::vector<RunOutcome>& results,
                  const std::filesystem::path& out) {
  std::filesystem::create_directories(out);
  // results.json through nlohmann::json: names (suite, datasets, trackers, errors) escaped.
  using json_t = nlohmann::ordered_json;
  auto rounded = [](double v, int decimals) {
    return std::isfinite(v) ? std::stod(fmt::format("{:.{}f}", v, decimals)) : v;
  };
  json_t json;
  json["suite"] = s.name;
  json["seeds"] = s.seeds;
  json["datasets"] = json_t::array();
  std::string md = fmt::format(
      "# {}\n\nμ, σ: mean and standard deviation over frames of the mean error of the 15 joints "
      "(mm); μθ, σθ: the same for the mean absolute joint-angle error (degrees; "
      "docs/metrics.md). Each cell: mean ± spread (standard deviation) over {} seed{}.\n",
      s.name, s.seeds.size(), s.seeds.size() == 1 ? "" : "s");
  json_t failed_json = json_t::array();
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (!results[i].ok)
      failed_json.push_back({{"dataset", s.datasets[std::size_t(runs[i].dataset)].name},
                             {"tracker", s.trackers[std::size_t(runs[i].tracker)].name},
                             {"seed", runs[i].seed},
                             {"error", results[i].error}});
  for (std::size_t d = 0; d < s.datasets.size(); ++d) {
    const std::string ds = s.datasets[d].name;
    md += fmt::format(
        "\n## {}\n\n| tracker | μ (mm) | σ (mm) | μθ (deg) | σθ (deg) | frames/s (tracking) | frames/s (whole run) | "
        "evaluations/frame | runs | paper μ | paper μθ |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
        ds);
    json_t ds_json = {{"name", ds}, {"trackers", json_t::array()}, {"reductions", json_t::array()}};
    std::vector<MeanSd> mus(s.trackers.size()), mts(s.trackers.size());
    std::vector<double> fpss(s.trackers.size(), 0.0), wholes(s.trackers.size(), 0.0);
    // Per tracker: the worst frame over its seeds, the frames over 200 mm (all seeds), and
    // each joint angle's error (mean over seeds), for the table after the reductions.
    std::vector<double> worst(s.trackers.size(), 0.0);
    std::vector<int> over(s.trackers.size(), 0);
    std::vector<std::string> dof_names;
    std::vector<std::vector<double>> dof_err(s.trackers.size());
    std::vector<std::vector<double>> curves(s.trackers.size());
    std::vector<std::string> names;
    for (std::size_t t = 0; t < s.trackers.size(); ++t) {
      std::vector<double> mu, sg, mt, st, fps, whole, ev, seed_mu;
      std::vector<double> joints(15, 0.0);
      std::vector<double> curve;
      int ok = 0, bad = 0;
      json_t per_seed = json_t::object();
      for (std::size_t i = 0; i < runs.size(); ++i) {
        if (runs[i].dataset != int(d) || runs[i].tracker != int(t)) continue;
        const RunOutcome& m = results[i];
        if (!m.ok) {
          ++bad;
          continue;
        }
        ++ok;
        mu.push_back(m.mu);
        sg.push_back(m.sigma);
        mt.push_back(m.mu_theta);
        st.push_back(m.sigma_theta);
        fps.push_back(m.fps);
        whole.push_back(m.fps_whole);
        ev.push_back(m.evaluations);
        per_seed[std::to_string(runs[i].seed)] = rounded(m.mu, 3);
        for (std::size_t j = 0; j < 15 && j < m.per_joint.size(); ++j) joints[j] += m.per_joint[j];
        for (const double e : m.frame_error) {
          worst[t] = std::max(worst[t], e);
          over[t] += e > 200.0;
        }
        if (dof_names.empty())
          for (const auto& [name, v] : m.per_dof) dof_names.push_back(name);
        if (dof_err[t].empty()) dof_err[t].assign(dof_names.size(), 0.0);
        for (std::size_t k = 0; k < dof_names.size() && k < m.per_dof.size(); ++k)
          if (m.per_dof[k].first == dof_names[k]) dof_err[t][k] += m.per_dof[k].second;
        if (curve.empty()) curve.assign(m.frame_error.size(), 0.0);
        for (std::size_t f = 0; f < curve.size() && f < m.frame_error.size(); ++f) curve[f] += m.frame_error[f];
      }
      for (auto& v : joints) v /= std::max(ok, 1);
      for (auto& v : curve) v /= std::max(ok, 1);
      for (auto& v : dof_err[t]) v /= std::max(ok, 1);
      curves[t] = curve;
      names.push_back(s.trackers[t].name);
      mus[t] = mean_sd(mu);
      mts[t] = mean_sd(mt);
      fpss[t] = mean_sd(fps).mean;
      wholes[t] = mean_sd(whole).mean;
      const auto f = [](const MeanSd& x, int prec) {
        return fmt::format("{:.{}f} ± {:.{}f}", x.mean, prec, x.sd, prec);
      };
      md += fmt::format("| {} | {} | {} | {} | {} | {:.0f} | {:.0f} | {:.0f} | {}{} | {} | {} |\n", s.trackers[t].name,
                        f(mus[t], 1), f(mean_sd(sg), 1), f(mts[t], 2), f(mean_sd(st), 2), mean_sd(fps).mean,
                        mean_sd(whole).mean, mean_sd(ev).mean, ok, bad ? fmt::format(" ({} failed)", bad) : "",
                        paper(s.trackers[t].paper_mu), paper(s.trackers[t].paper_mu_theta));
      auto js = [&](const MeanSd& x) { return json_t{{"mean", rounded(x.mean, 3)}, {"sd", rounded(x.sd, 3)}}; };
      json_t pj = json_t::object();
      for (std::size_t j = 0; j < kJointNames.size(); ++j) pj[std::string(kJointNames[j])] = rounded(joints[j], 3);
      ds_json["trackers"].push_back({{"name", s.trackers[t].name},
                                     {"runs", ok},
                                     {"failed", bad},
                                     {"mean_joint_error_mm", js(mus[t])},
                                     {"std_joint_error_mm", js(mean_sd(sg))},
                                     {"mean_angle_error_deg", js(mts[t])},
                                     {"std_angle_error_deg", js(mean_sd(st))},
                                     {"evaluations_per_frame", rounded(mean_sd(ev).mean, 0)},
                                     {"per_joint_error_mm", pj},
                                     {"seed_mean_joint_error_mm", per_seed}});
    }
    md +=
        "\nRelative reductions (1 - later / earlier), ours and the paper's:\n\n| from → to | μ | μθ | paper μ | paper "
        "μθ |\n|---|---|---|---|---|\n";
    for (std::size_t a = 0; a < s.trackers.size(); ++a)
      for (std::size_t b = a + 1; b < s.trackers.size(); ++b) {
        const double rm = 1 - mus[b].mean / mus[a].mean, rt = 1 - mts[b].mean / mts[a].mean;
        const auto& A = s.trackers[a];
        const auto& B = s.trackers[b];
        std::optional<double> pm, pt;
        if (A.paper_mu && B.paper_mu) pm = 1 - *B.paper_mu / *A.paper_mu;
        if (A.paper_mu_theta && B.paper_mu_theta) pt = 1 - *B.paper_mu_theta / *A.paper_mu_theta;
        auto pc = [](const std::optional<double>& v) {
          return v ? fmt::format("{:.1f}%", 100 * *v) : std::string("-");
        };
        md += fmt::format("| {} → {} | {:.1f}% | {:.1f}% | {} | {} |\n", A.name, B.name, 100 * rm, 100 * rt, pc(pm),
                          pc(pt));
        ds_json["reductions"].push_back(
            {{"from", A.name}, {"to", B.name}, {"mu", rounded(rm, 4)}, {"mu_theta", rounded(rt, 4)}});
      }
    // Where the error is: the worst frame, and each joint angle (the DoFs that μθ averages).
    md +=
        "\nThe worst frame (the mean joint error of the worst frame of any seed), the frames over 200 mm (all "
        "seeds), and each joint angle's error (deg, mean over seeds):\n\n| |";
    for (const auto& t : s.trackers) md += fmt::format(" {} |", t.name);
    md += "\n|---|";
    for (std::size_t t = 0; t < s.trackers.size(); ++t) md += "---|";
    md += "\n| worst frame (mm) |";
    for (std::size_t t = 0; t < s.trackers.size(); ++t) md += fmt::format(" {:.0f} |", worst[t]);
    md += "\n| frames over 200 mm |";
    for (std::size_t t = 0; t < s.trackers.size(); ++t) md += fmt::format(" {} |", over[t]);
    md += "\n";
    for (std::size_t k = 0; k < dof_names.size(); ++k) {
      md += fmt::format("| {} |", dof_names[k]);
      for (std::size_t t = 0; t < s.trackers.size(); ++t)
        md += k < dof_err[t].size() ? fmt::format(" {:.1f} |", dof_err[t][k]) : std::string(" - |");
      md += "\n";
    }
    for (std::size_t t = 0; t < s.trackers.size(); ++t) {
      json_t pd = json_t::object();
      for (std::size_t k = 0; k < dof_names.size() && k < dof_err[t].size(); ++k)
        pd[dof_names[k]] = rounded(dof_err[t][k], 3);
      ds_json["trackers"][t]["per_dof_error_deg"] = pd;
      ds_json["trackers"][t]["worst_frame_error_mm"] = rounded(worst[t], 3);
      ds_json["trackers"][t]["frames_over_200_mm"] = over[t];
    }
    json["datasets"].push_back(ds_json);
    // Sweeps: the error against the swept value, with each point's frames per second. Groups
    // that sweep the same key share one plot (e.g. every tracker's budget).
    std::vector<std::string> keys;
    for (const auto& t : s.trackers)
      if (!t.sweep_key.empty() && std::find(keys.begin(), keys.end(), t.sweep_key) == keys.end())
        keys.push_back(t.sweep_key);
    for (const auto& key : keys) {
      std::vector<std::string> groups;
      for (const auto& t : s.trackers)
        if (t.sweep_key == key && std::find(groups.begin(), groups.end(), t.sweep_group) == groups.end())
          groups.push_back(t.sweep_group);
      std::vector<std::vector<double>> mu_g;
      std::vector<std::vector<std::string>> labels;
      std::vector<double> all_xs;
      for (const auto& g : groups) {
        std::vector<double> xs, mu, mt, fp, wh;
        for (std::size_t t = 0; t < s.trackers.size(); ++t)
          if (s.trackers[t].sweep_group == g && s.trackers[t].sweep_key == key) {
            xs.push_back(s.trackers[t].sweep_value);
            mu.push_back(mus[t].mean);
            mt.push_back(mts[t].mean);
            fp.push_back(fpss[t]);
            wh.push_back(wholes[t]);
          }
        md += fmt::format(
            "\n{} with `{}` swept:\n\n| {} | μ (mm) | μθ (deg) | frames/s (tracking) | frames/s (whole run) |\n"
            "|---|---|---|---|---|\n",
            g, key, key);
        for (std::size_t k = 0; k < xs.size(); ++k)
          md += fmt::format("| {} | {:.1f} | {:.2f} | {:.1f} | {:.1f} |\n", xs[k], mu[k], mt[k], fp[k], wh[k]);
        std::vector<std::string> lab;
        for (const double f : fp) lab.push_back(fmt::format("{:.0f}/s", f));
        labels.push_back(lab);
        mu_g.push_back(mu);
        if (all_xs.empty()) all_xs = xs;
        else if (all_xs != xs) all_xs.clear();  // different values per group: one plot each below
      }
      const bool decades =
          !all_xs.empty() && all_xs.front() > 0 &&
          *std::max_element(all_xs.begin(), all_xs.end()) >= 10 * *std::min_element(all_xs.begin(), all_xs.end());
      if (!all_xs.empty()) {
        const std::string plot = fmt::format("sweep_{}_{}.png", slug(ds), slug(key));
        plot_lines(out / plot, fmt::format("{}: mean joint error against {} (labels: tracking frames/s)", ds, key),
                   "mm", groups, mu_g, all_xs, key, decades, &labels);
        md += fmt::format("\n![sweep]({})\n", plot);
      } else {
        for (std::size_t k = 0; k < groups.size(); ++k) {
          std::vector<double> xs;
          for (const auto& t : s.trackers)
            if (t.sweep_group == groups[k] && t.sweep_key == key) xs.push_back(t.sweep_value);
          const std::string plot = fmt::format("sweep_{}_{}.png", slug(ds), slug(groups[k]));
          const std::vector<std::vector<std::string>> one = {labels[k]};
          plot_lines(out / plot, fmt::format("{}: {} swept, mean joint error (mean over seeds)", ds, groups[k]), "mm",
                     {groups[k]}, {mu_g[k]}, xs, key, false, &one);
          md += fmt::format("\n![sweep]({})\n", plot);
        }
      }
    }
    // Error over time (seed mean) and each tracker's Fig. 5 (its first seed's run).
    std::vector<double> xs;
    std::size_t longest = 0;
    for (const auto& c : curves) longest = std::max(longest, c.size());
    for (std::size_t f = 0; f < longest; ++f) xs.push_back(double(f));
    const std::string plot = fmt::format("error_{}.png", slug(ds));
    plot_lines(out / plot, fmt::format("{}: mean joint error per frame (mean over seeds)", ds), "mm", names, curves, xs,
               "frame");
    md += fmt::format("\n![error over time]({})\n", plot);
    for (std::size_t t = 0; t < s.trackers.size(); ++t)
      for (std::size_t i = 0; i < runs.size(); ++i)
        if (runs[i].dataset == int(d) && runs[i].tracker == int(t) && results[i].ok &&
            std::filesystem::exists(runs[i].dir / "angles.png")) {
          const std::string a = fmt::format("angles_{}_{}.png", slug(ds), slug(s.trackers[t].name));
          std::filesystem::copy_file(runs[i].dir / "angles.png", out / a,
                                     std::filesystem::copy_options::overwrite_existing);
          md += fmt::format(
              "\n{} (seed {}), elbow and knee angles against the ground truth (the paper's Fig. 5):\n\n![{}]({})\n",
              s.trackers[t].name, runs[i].seed, s.trackers[t].name, a);
          break;
        }
  }
  json["failed"] = failed_json;
  if (!failed_json.empty()) {
    md += "\n## Failed runs\n\n";
    for (std::size_t i = 0; i < runs.size(); ++i)
      if (!results[i].ok)
        md += fmt::format("- {} / {} / seed {}: {}\n", s.datasets[std::size_t(runs[i].dataset)].name,
                          s.trackers[std::size_t(runs[i].tracker)].name, runs[i].seed, results[i].error);
  }
  write_text_atomically(out / "results.json", json.dump(2, ' ', false, json_t::error_handler_t::replace) + "\n");
  write_text_atomically(out / "results.md", md);
}

}  // namespace mocap::pipeline
