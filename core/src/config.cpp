#include "mocap/config.h"

#include "mocap/error.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace mocap {

struct Config::State {
  toml::table root;
  std::string source;
  std::set<const toml::node*> used;
  std::vector<Config::Setting> reads;  // every get(): the value in effect, in the order read
};

namespace {

const toml::table* as_table(const void* p) { return static_cast<const toml::table*>(p); }

std::string position(const std::string& source, const toml::node& n) {
  const auto& b = n.source().begin;
  // A value set from the command line (Config::set) names its own origin.
  if (n.source().path && *n.source().path != source) return *n.source().path;
  if (b.line == 0) return source;
  return fmt::format("{}:{}:{}", source, b.line, b.column);
}

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    default:
      return "nothing";
  }
}

template <class T>
struct Converter;

template <>
struct Converter<bool> {
  static constexpr const char* expected = "a boolean";
  static std::optional<bool> from(const toml::node& n) { return n.value_exact<bool>(); }
};
template <>
struct Converter<std::int64_t> {
  static constexpr const char* expected = "an integer";
  static std::optional<std::int64_t> from(const toml::node& n) { return n.value_exact<std::int64_t>(); }
};
template <>
struct Converter<int> {
  static constexpr const char* expected = "an integer";
  static std::optional<int> from(const toml::node& n) {
    auto v = n.value_exact<std::int64_t>();
    if (!v || *v < std::numeric_limits<int>::min() || *v > std::numeric_limits<int>::max()) return std::nullopt;
    return static_cast<int>(*v);
  }
};
template <>
struct Converter<double> {
  static constexpr const char* expected = "a number";
  static std::optional<double> from(const toml::node& n) {
    if (auto i = n.value_exact<std::int64_t>()) return static_cast<double>(*i);
    return n.value_exact<double>();
  }
};
template <>
struct Converter<std::string> {
  static constexpr const char* expected = "a string";
  static std::optional<std::string> from(const toml::node& n) { return n.value_exact<std::string>(); }
};
template <>
struct Converter<std::vector<double>> {
  static constexpr const char* expected = "an array of numbers";
  static std::optional<std::vector<double>> from(const toml::node& n) {
    const auto* a = n.as_array();
    if (!a) return std::nullopt;
    std::vector<double> out;
    for (const auto& e : *a) {
      auto v = Converter<double>::from(e);
      if (!v) return std::nullopt;
      out.push_back(*v);
    }
    return out;
  }
};
template <>
struct Converter<std::vector<std::string>> {
  static constexpr const char* expected = "an array of strings";
  static std::optional<std::vector<std::string>> from(const toml::node& n) {
    const auto* a = n.as_array();
    if (!a) return std::nullopt;
    std::vector<std::string> out;
    for (const auto& e : *a) {
      auto v = e.value_exact<std::string>();
      if (!v) return std::nullopt;
      out.push_back(*v);
    }
    return out;
  }
};
template <>
struct Converter<Eigen::Vector3d> {
  static constexpr const char* expected = "an array of 3 numbers";
  static std::optional<Eigen::Vector3d> from(const toml::node& n) {
    auto v = Converter<std::vector<double>>::from(n);
    if (!v || v->size() != 3) return std::nullopt;
    return Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
  }
};

bool finite_value(const double& v) { return std::isfinite(v); }
template <class T>
bool finite_value(const T&) {
  return true;
}
bool finite_value(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}
bool finite_value(const Eigen::Vector3d& v) { return v.allFinite(); }

}  // namespace

Config::Config(std::shared_ptr<State> state, const void* table, std::string prefix)
    : state_(std::move(state)), table_(table), prefix_(std::move(prefix)) {}

Config Config::load(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open the file (missing or unreadable)", file.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw Error(fmt::format("{}: read error", file.string()));
  return parse(ss.str(), file.string());
}

void Config::set(std::string_view dotted_key, std::string_view toml_value, const std::string& origin) {
  if (table_ != static_cast<const void*>(&state_->root))
    throw Error(fmt::format("{}: only a whole config can be changed", origin));
  std::vector<std::string> parts;
  std::string key(dotted_key);
  for (std::size_t at = 0;;) {
    const auto dot = key.find('.', at);
    parts.push_back(key.substr(at, dot - at));
    if (dot == std::string::npos) break;
    at = dot + 1;
  }
  for (const auto& p : parts)
    if (p.empty()) throw Error(fmt::format("{}: '{}' is not a key (section.name)", origin, key));
  toml::table parsed;
  try {
    parsed = toml::parse(fmt::format("value = {}\n", toml_value), origin);
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("{}: '{}' is not a TOML value: {}", origin, toml_value, e.description()));
  }
  toml::table* t = &state_->root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    toml::node* n = t->get(parts[i]);
    if (!n) n = &t->insert_or_assign(parts[i], toml::table{}).first->second;
    if (!n->is_table()) throw Error(fmt::format("{}: '{}' is not a table", origin, parts[i]));
    t = n->as_table();
  }
  t->insert_or_assign(parts.back(), std::move(*parsed.get("value")));
}

Config Config::parse(std::string_view text, std::string source) {
  auto state = std::make_shared<State>();
  state->source = std::move(source);
  try {
    state->root = toml::parse(text, state->source);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw Error(fmt::format("{}:{}:{}: TOML syntax error: {}", state->source, b.line, b.column, e.description()));
  }
  const void* root = &state->root;
  return Config(std::move(state), root, "");
}

Config Config::empty(std::string source) { return parse("", std::move(source)); }

const void* Config::node(std::string_view key) const { return as_table(table_)->get(key); }

bool Config::has(std::string_view key) const { return node(key) != nullptr; }

std::string Config::where(std::string_view key) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  std::string pos = n ? position(state_->source, *n) : where();
  return fmt::format("{}: key '{}{}'", pos, prefix_, key);
}

std::string Config::where() const { return position(state_->source, *as_table(table_)); }

void Config::fail(std::string_view key, std::string_view message) const {
  throw Error(fmt::format("{}: {}", where(key), message));
}

const std::string& Config::source() const { return state_->source; }

std::filesystem::path Config::directory() const {
  std::filesystem::path p(state_->source);
  return p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
}

template <class T>
std::optional<T> Config::find(std::string_view key) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return std::nullopt;
  state_->used.insert(n);
  auto v = Converter<T>::from(*n);
  if (!v) fail(key, fmt::format("expected {}, got {}", Converter<T>::expected, type_name(*n)));
  if (!finite_value(*v)) fail(key, "the value is not a finite number");
  return v;
}

namespace {
std::string as_text(bool v) { return v ? "true" : "false"; }
std::string as_text(int v) { return std::to_string(v); }
std::string as_text(std::int64_t v) { return std::to_string(v); }
std::string as_text(double v) { return fmt::format("{}", v); }
std::string as_text(const std::string& v) { return fmt::format("\"{}\"", v); }
std::string as_text(const std::vector<double>& v) { return fmt::format("[{}]", fmt::join(v, ", ")); }
std::string as_text(const std::vector<std::string>& v) { return fmt::format("[\"{}\"]", fmt::join(v, "\", \"")); }
std::string as_text(const Eigen::Vector3d& v) { return fmt::format("[{}, {}, {}]", v.x(), v.y(), v.z()); }
}  // namespace

template <class T>
T Config::get(std::string_view key, const T& fallback) const {
  auto v = find<T>(key);
  const std::string name = prefix_ + std::string(key);
  auto& reads = state_->reads;
  Setting now{name, as_text(v ? *v : fallback), v.has_value()};
  const auto it = std::find_if(reads.begin(), reads.end(), [&](const Setting& r) { return r.key == name; });
  if (it != reads.end()) *it = std::move(now);
  else reads.push_back(std::move(now));
  return v ? *v : fallback;
}

std::vector<Config::Setting> Config::settings() const {
  std::vector<Setting> out;
  for (const auto& r : state_->reads)
    if (r.key.starts_with(prefix_)) out.push_back({r.key.substr(prefix_.size()), r.value, r.given});
  return out;
}

template <class T>
T Config::require(std::string_view key) const {
  auto v = find<T>(key);
  if (!v) fail(key, fmt::format("is required ({}) but missing", Converter<T>::expected));
  return *v;
}

#define MOCAP_CONFIG_INSTANTIATE(T)                                  \
  template std::optional<T> Config::find<T>(std::string_view) const; \
  template T Config::get<T>(std::string_view, const T&) const;       \
  template T Config::require<T>(std::string_view) const;
MOCAP_CONFIG_INSTANTIATE(bool)
MOCAP_CONFIG_INSTANTIATE(int)
MOCAP_CONFIG_INSTANTIATE(std::int64_t)
MOCAP_CONFIG_INSTANTIATE(double)
MOCAP_CONFIG_INSTANTIATE(std::string)
MOCAP_CONFIG_INSTANTIATE(std::vector<double>)
MOCAP_CONFIG_INSTANTIATE(std::vector<std::string>)
MOCAP_CONFIG_INSTANTIATE(Eigen::Vector3d)
#undef MOCAP_CONFIG_INSTANTIATE

double Config::get_in_range(std::string_view key, double fallback, double lo, double hi) const {
  double v = get<double>(key, fallback);
  if (!(v >= lo && v <= hi)) fail(key, fmt::format("value {} is out of range [{}, {}]", v, lo, hi));
  return v;
}

std::int64_t Config::get_in_range(std::string_view key, std::int64_t fallback, std::int64_t lo, std::int64_t hi) const {
  std::int64_t v = get<std::int64_t>(key, fallback);
  if (v < lo || v > hi) fail(key, fmt::format("value {} is out of range [{}, {}]", v, lo, hi));
  return v;
}

std::string Config::get_choice(std::string_view key, const std::string& fallback,
                               const std::vector<std::string>& choices) const {
  std::string v = get<std::string>(key, fallback);
  for (const auto& c : choices)
    if (c == v) return v;
  fail(key, fmt::format("'{}' is not one of: {}", v, fmt::join(choices, ", ")));
}

Config Config::table(std::string_view key) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) {
    // An absent table reads as empty; it lives in the shared state so pointers stay valid.
    static const toml::table kEmpty;
    return Config(state_, &kEmpty, fmt::format("{}{}.", prefix_, key));
  }
  state_->used.insert(n);
  const auto* t = n->as_table();
  if (!t) fail(key, fmt::format("expected a table, got {}", type_name(*n)));
  return Config(state_, t, fmt::format("{}{}.", prefix_, key));
}

std::vector<Config> Config::tables(std::string_view key) const {
  std::vector<Config> out;
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) return out;
  state_->used.insert(n);
  const auto* a = n->as_array();
  if (!a) fail(key, fmt::format("expected an array of tables ([[{}]]), got {}", key, type_name(*n)));
  std::size_t i = 0;
  for (const auto& e : *a) {
    const auto* t = e.as_table();
    if (!t) fail(key, fmt::format("element {} is {}, expected a table", i, type_name(e)));
    state_->used.insert(t);
    out.emplace_back(state_, t, fmt::format("{}{}[{}].", prefix_, key, i));
    ++i;
  }
  return out;
}

std::vector<std::string> Config::keys() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : *as_table(table_)) out.emplace_back(k.str());
  return out;
}

namespace {
void collect_unused(const Config::State& s, const toml::table& t, const std::string& prefix,
                    std::vector<std::string>& out) {
  for (const auto& [k, v] : t) {
    std::string name = prefix + std::string(k.str());
    if (!s.used.count(&v)) {
      const auto& kb = k.source().begin;
      const std::string at = kb.line ? fmt::format("{}:{}:{}", s.source, kb.line, kb.column) : position(s.source, v);
      out.push_back(fmt::format("{}: unknown key '{}'", at, name));
      continue;
    }
    if (const auto* sub = v.as_table()) {
      collect_unused(s, *sub, name + ".", out);
    } else if (const auto* arr = v.as_array()) {
      std::size_t i = 0;
      for (const auto& e : *arr) {
        if (const auto* et = e.as_table()) collect_unused(s, *et, fmt::format("{}[{}].", name, i), out);
        ++i;
      }
    }
  }
}
}  // namespace

void Config::check_unused() const {
  std::vector<std::string> problems;
  collect_unused(*state_, *as_table(table_), prefix_, problems);
  if (!problems.empty()) throw Error(fmt::format("{}", fmt::join(problems, "\n")));
}

std::filesystem::path Config::get_path(std::string_view key, const std::filesystem::path& fallback) const {
  auto v = find<std::string>(key);
  if (!v) return fallback;
  std::filesystem::path p(*v);
  return p.is_absolute() ? p : directory() / p;
}

std::filesystem::path Config::require_path(std::string_view key) const {
  auto v = require<std::string>(key);
  std::filesystem::path p(v);
  return p.is_absolute() ? p : directory() / p;
}

}  // namespace mocap
