#include "mocap/pipeline/run_metrics.h"

#include "mocap/atomic_file.h"
#include "mocap/error.h"

#include <fmt/format.h>

#include <limits>
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <fstream>
#include <sstream>

namespace mocap::pipeline {

namespace {

using json = nlohmann::ordered_json;

// v to `decimals` places, as the nearest double to that decimal (so that it prints as one).
double round_to(double v, int decimals) {
  return std::isfinite(v) ? std::stod(fmt::format("{:.{}f}", v, decimals)) : v;
}
double r3(double v) { return round_to(v, 3); }
double r4(double v) { return round_to(v, 4); }

json named(const std::vector<std::pair<std::string, double>>& v, double (*round)(double)) {
  json o = json::object();
  for (const auto& [k, x] : v) o[k] = round(x);
  return o;
}

std::vector<std::pair<std::string, double>> named_from(const json& o) {
  std::vector<std::pair<std::string, double>> v;
  for (auto it = o.begin(); it != o.end(); ++it) v.emplace_back(it.key(), it.value().get<double>());
  return v;
}

}  // namespace

std::string RunMetrics::to_json() const {
  json j;
  j["filter"] = filter;
  j["frames"] = frames;
  j["interrupted"] = interrupted;
  j["fps"] = round_to(fps, 2);
  j["fps_whole_run"] = round_to(fps_whole_run, 2);
  j["evaluations_per_frame"] = evaluations_per_frame;
  if (mean_joint_error_mm) {
    j["mean_joint_error_mm"] = r3(*mean_joint_error_mm);
    j["std_joint_error_mm"] = r3(std_joint_error_mm.value_or(NAN));
    j["per_joint_error_mm"] = named(per_joint_error_mm, r3);
  }
  if (mean_angle_error_deg) {
    j["mean_angle_error_deg"] = r3(*mean_angle_error_deg);
    j["std_angle_error_deg"] = r3(std_angle_error_deg.value_or(NAN));
    if (!per_dof_error_deg.empty()) j["per_dof_error_deg"] = named(per_dof_error_deg, r3);
  }
  auto list = [](const std::vector<double>& v) {
    json a = json::array();
    for (const double x : v) a.push_back(r3(x));
    return a;
  };
  if (!frame_joint_error_mm.empty()) j["frame_joint_error_mm"] = list(frame_joint_error_mm);
  if (!frame_angle_error_deg.empty()) j["frame_angle_error_deg"] = list(frame_angle_error_deg);
  if (mean_silhouette_iou) {
    j["silhouette_iou"] = named(silhouette_iou, r4);
    j["mean_silhouette_iou"] = r4(*mean_silhouette_iou);
  }
  if (mean_hull_iou) {
    j["hull_iou"] = named(hull_iou, r4);
    j["mean_hull_iou"] = r4(*mean_hull_iou);
  }
  if (!frame_silhouette_iou.empty()) {
    json f = json::object(), model = json::array(), hull = json::array();
    for (const auto& v : frame_silhouette_iou) {
      f["frame"].push_back(v.frame);
      model.push_back(r4(v.model));
      hull.push_back(r4(v.hull));
    }
    f["model"] = model;
    f["hull"] = hull;
    j["frame_silhouette_iou"] = f;
  }
  j["filter_steps"] = filter_steps;
  j["seconds_per_step"] = round_to(seconds_per_step, 6);
  j["evaluations_per_step"] = evaluations_per_step;
  j["limb_search_moves"] = limb_search_moves;
  j["tracker_evaluations_per_s"] = round_to(tracker_evaluations_per_s, 1);
  j["likelihood_share_of_steps"] = r4(likelihood_share_of_steps);
  j["seconds"] = {{"decode", r3(seconds.decode)},
                  {"segment", r3(seconds.segment)},
                  {"carve", r3(seconds.carve)},
                  {"track", r3(seconds.track)}};
  if (smoothed) {
    j["smoothed"] = {{"lag", smoothed->lag}};
    if (smoothed->mean_joint_error_mm) j["smoothed"]["mean_joint_error_mm"] = r3(*smoothed->mean_joint_error_mm);
    if (smoothed->mean_angle_error_deg) j["smoothed"]["mean_angle_error_deg"] = r3(*smoothed->mean_angle_error_deg);
  }
  if (pose_refine)
    j["pose_refine"] = {{"feedback", pose_refine->feedback},
                        {"seconds", r3(pose_refine->seconds)},
                        {"mean_iou_before", r4(pose_refine->mean_iou_before)},
                        {"mean_iou_after", r4(pose_refine->mean_iou_after)},
                        {"scored_per_frame", r3(pose_refine->scored_per_frame)},
                        {"moves_per_frame", r3(pose_refine->moves_per_frame)}};
  if (clip_backgrounds)
    j["clip_backgrounds"] = {{"passes", clip_backgrounds->passes},
                             {"seconds", r3(clip_backgrounds->seconds)},
                             {"filled", named(clip_backgrounds->filled, r4)}};
  if (calibration)
    j["calibration"] = {{"data", calibration->data},
                        {"frames", calibration->frames},
                        {"rounds", calibration->rounds},
                        {"frames_used", calibration->frames_used},
                        {"seconds", r3(calibration->seconds)},
                        {"iou_before", r4(calibration->iou_before)},
                        {"iou_after", r4(calibration->iou_after)},
                        {"body", calibration->body}};
  // Invalid UTF-8 in a name (a camera named by bytes) is replaced, not a reason to fail a run.
  return j.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

RunMetrics RunMetrics::from_json(const std::string& text, const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for a number too large
    throw Error(fmt::format("{}: not valid JSON ({})", source, e.what()));
  }
  RunMetrics m;
  // A count: a whole number in range (nlohmann's get<int>() of 3e21 would be undefined).
  auto count = [&](const json& v, const char* key, std::int64_t max) -> std::int64_t {
    const bool whole =
        v.is_number_integer() && !(v.is_number_unsigned() && v.get<std::uint64_t>() > std::uint64_t(max));
    if (!whole || v.get<std::int64_t>() < 0 || v.get<std::int64_t>() > max)
      throw Error(
          fmt::format("{}: not a mocap-run metrics file ('{}' must be a whole number from 0 to {})", source, key, max));
    return v.get<std::int64_t>();
  };
  auto count_or = [&](const char* key, std::int64_t max) -> std::int64_t {
    return j.contains(key) ? count(j[key], key, max) : 0;
  };
  try {
    m.filter = j.at("filter").get<std::string>();
    m.frames = int(count(j.at("frames"), "frames", std::numeric_limits<int>::max()));
    m.interrupted = j.at("interrupted").get<bool>();
    m.fps = j.at("fps").get<double>();
    m.fps_whole_run = j.at("fps_whole_run").get<double>();
    m.evaluations_per_frame =
        count(j.at("evaluations_per_frame"), "evaluations_per_frame", std::numeric_limits<std::int64_t>::max());
    auto opt = [&](const char* key) -> std::optional<double> {
      if (!j.contains(key) || j[key].is_null()) return std::nullopt;
      return j[key].get<double>();
    };
    m.mean_joint_error_mm = opt("mean_joint_error_mm");
    m.std_joint_error_mm = opt("std_joint_error_mm");
    m.mean_angle_error_deg = opt("mean_angle_error_deg");
    m.std_angle_error_deg = opt("std_angle_error_deg");
    if (j.contains("per_joint_error_mm")) m.per_joint_error_mm = named_from(j["per_joint_error_mm"]);
    if (j.contains("per_dof_error_deg")) m.per_dof_error_deg = named_from(j["per_dof_error_deg"]);
    if (j.contains("frame_joint_error_mm"))
      m.frame_joint_error_mm = j["frame_joint_error_mm"].get<std::vector<double>>();
    if (j.contains("frame_angle_error_deg"))
      m.frame_angle_error_deg = j["frame_angle_error_deg"].get<std::vector<double>>();
    if (j.contains("silhouette_iou")) m.silhouette_iou = named_from(j["silhouette_iou"]);
    m.mean_silhouette_iou = opt("mean_silhouette_iou");
    if (j.contains("hull_iou")) m.hull_iou = named_from(j["hull_iou"]);
    m.mean_hull_iou = opt("mean_hull_iou");
    if (j.contains("frame_silhouette_iou")) {
      const json& f = j["frame_silhouette_iou"];
      const auto frames = f.at("frame").get<std::vector<int>>();
      const auto model = f.at("model").get<std::vector<double>>(), hull = f.at("hull").get<std::vector<double>>();
      if (model.size() != frames.size() || hull.size() != frames.size())
        throw Error(
            fmt::format("{}: not a mocap-run metrics file ('frame_silhouette_iou' lists differ in length)", source));
      for (std::size_t i = 0; i < frames.size(); ++i) m.frame_silhouette_iou.push_back({frames[i], model[i], hull[i]});
    }
    m.filter_steps = count_or("filter_steps", std::numeric_limits<std::int64_t>::max());
    m.seconds_per_step = j.value("seconds_per_step", 0.0);
    m.evaluations_per_step = count_or("evaluations_per_step", std::numeric_limits<std::int64_t>::max());
    m.tracker_evaluations_per_s = j.value("tracker_evaluations_per_s", 0.0);
    m.limb_search_moves = count_or("limb_search_moves", std::numeric_limits<std::int64_t>::max());
    m.likelihood_share_of_steps = j.value("likelihood_share_of_steps", 0.0);
    if (j.contains("seconds")) {
      const json& s = j["seconds"];
      m.seconds = {s.value("decode", 0.0), s.value("segment", 0.0), s.value("carve", 0.0), s.value("track", 0.0)};
    }
    if (j.contains("smoothed")) {
      const json& sm = j["smoothed"];
      RunMetrics::Smoothed v;
      v.lag = int(count(sm.at("lag"), "smoothed.lag", 1000));
      if (sm.contains("mean_joint_error_mm")) v.mean_joint_error_mm = sm["mean_joint_error_mm"].get<double>();
      if (sm.contains("mean_angle_error_deg")) v.mean_angle_error_deg = sm["mean_angle_error_deg"].get<double>();
      m.smoothed = v;
    }
    if (j.contains("pose_refine")) {
      const json& r = j["pose_refine"];
      RunMetrics::PoseRefine v;
      v.feedback = r.at("feedback").get<bool>();
      v.seconds = r.at("seconds").get<double>();
      v.mean_iou_before = r.at("mean_iou_before").get<double>();
      v.mean_iou_after = r.at("mean_iou_after").get<double>();
      v.scored_per_frame = r.at("scored_per_frame").get<double>();
      v.moves_per_frame = r.at("moves_per_frame").get<double>();
      m.pose_refine = v;
    }
    if (j.contains("clip_backgrounds")) {
      const json& c = j["clip_backgrounds"];
      RunMetrics::ClipBackgrounds v;
      v.passes = int(count(c.at("passes"), "clip_backgrounds.passes", 100));
      v.seconds = c.at("seconds").get<double>();
      v.filled = named_from(c.at("filled"));
      m.clip_backgrounds = v;
    }
    if (j.contains("calibration")) {
      const json& c = j["calibration"];
      m.calibration = RunMetrics::Calibration{c.at("data").get<std::string>(),
                                              int(count(c.at("frames"), "calibration.frames", 100'000)),
                                              int(count(c.at("rounds"), "calibration.rounds", 100)),
                                              int(count(c.at("frames_used"), "calibration.frames_used", 100'000)),
                                              c.at("seconds").get<double>(),
                                              c.at("iou_before").get<double>(),
                                              c.at("iou_after").get<double>(),
                                              c.at("body").get<std::string>()};
    }
  } catch (const json::exception& e) {
    throw Error(fmt::format("{}: not a mocap-run metrics file ({})", source, e.what()));
  }
  return m;
}

void RunMetrics::write(const std::filesystem::path& file) const { write_text_atomically(file, to_json()); }

RunMetrics RunMetrics::read(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot be read", file.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  return from_json(ss.str(), file.string());
}

}  // namespace mocap::pipeline
