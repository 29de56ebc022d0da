// Typed, checked access to TOML configuration (toml++ underneath).
//
// Every read records the key; check_unused() then reports each key nobody asked for, so a
// misspelt option is an error rather than silence. Errors name file, line, column and the
// dotted key: "run.toml:12:1: key 'filter.particles': expected an integer, got a string".
#pragma once

#include <Eigen/Core>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace mocap {

class Config {
 public:
  /// Parse a TOML file. Throws mocap::Error naming the file and the parse error position.
  static Config load(const std::filesystem::path& file);
  /// Parse TOML text; `source` names it in messages.
  static Config parse(std::string_view text, std::string source);
  /// An empty table (all defaults).
  static Config empty(std::string source = "<defaults>");
  /// Sets `dotted_key` (e.g. "filter.alpha") to `toml_value` (TOML: 0.3, "eq8", [1, 2]) in a
  /// root config, creating tables on the way; errors name `origin` (e.g. "--set filter.alpha=x").
  void set(std::string_view dotted_key, std::string_view toml_value, const std::string& origin);

  /// Supported T: bool, int, std::int64_t, double, std::string, std::vector<double>,
  /// std::vector<std::string>, Eigen::Vector3d. Integers are accepted where doubles are asked.
  template <class T>
  T get(std::string_view key, const T& fallback) const;
  template <class T>
  T require(std::string_view key) const;
  template <class T>
  std::optional<T> find(std::string_view key) const;

  /// A number in [lo, hi] (inclusive), else an error naming the range.
  double get_in_range(std::string_view key, double fallback, double lo, double hi) const;
  std::int64_t get_in_range(std::string_view key, std::int64_t fallback, std::int64_t lo, std::int64_t hi) const;
  /// One of `choices`, else an error listing them.
  std::string get_choice(std::string_view key, const std::string& fallback,
                         const std::vector<std::string>& choices) const;

  bool has(std::string_view key) const;
  /// A sub-table (empty if absent). Reading it marks it used; its keys are tracked too.
  Config table(std::string_view key) const;
  /// An array of tables ([[key]]); empty if absent.
  std::vector<Config> tables(std::string_view key) const;
  /// Keys of this table in document order.
  std::vector<std::string> keys() const;

  /// A value read with get() (or get_in_range, get_choice): the key below this table, the value
  /// in effect as TOML text, and whether the file gave it (else it is the default).
  struct Setting {
    std::string key, value;
    bool given = false;
  };
  /// Every setting read so far below this table, in the order first read: what a component
  /// (a filter plugin, say) actually runs with, defaults included.
  std::vector<Setting> settings() const;

  /// Throws mocap::Error listing every key below this table that was never read.
  void check_unused() const;

  /// "file:line:col: key 'a.b'" for messages about a key of this table.
  std::string where(std::string_view key) const;
  /// "file:line:col" of this table itself.
  std::string where() const;
  [[noreturn]] void fail(std::string_view key, std::string_view message) const;

  const std::string& source() const;
  /// Directory of the file this came from, for resolving relative paths.
  std::filesystem::path directory() const;
  /// A path value resolved relative to the config file's folder.
  std::filesystem::path get_path(std::string_view key, const std::filesystem::path& fallback) const;
  std::filesystem::path require_path(std::string_view key) const;

  struct State;
  Config(std::shared_ptr<State> state, const void* table, std::string prefix);

 private:
  const void* node(std::string_view key) const;
  std::shared_ptr<State> state_;
  const void* table_;  // toml::table*, kept opaque so toml++ stays out of public headers
  std::string prefix_;
};

}  // namespace mocap
