// Finding, loading and checking filter plugins.
//
// A name is looked up as <dir>/<name>.so in, in order: each folder of $MOCAP_PLUGIN_PATH
// (colon-separated), the folder lib/mocap/plugins beside the running program's bin/ (the
// build tree and the install tree have the same layout), and the install prefix's plugin
// folder. A value containing '/' or ending in .so is taken as a path. Plugins registered
// statically (in-tree plugins linked into a test) are found first.
#pragma once

#include "mocap/filter.h"
#include "mocap/plugin.h"

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace mocap {

/// $MOCAP_PLUGIN_PATH, then <exe>/../lib/mocap/plugins, then the install plugin folder.
std::vector<std::filesystem::path> default_plugin_dirs();

struct LoadedModule;

/// A live filter created from a plugin; its methods throw mocap::Error naming the plugin.
class FilterHandle {
 public:
  FilterHandle(std::shared_ptr<LoadedModule> module, const mocap_plugin_info* info, void* instance, int dof_count);
  ~FilterHandle();
  FilterHandle(const FilterHandle&) = delete;
  FilterHandle& operator=(const FilterHandle&) = delete;

  void reset(const Eigen::VectorXd& initial_pose);
  Estimate step(const FrameContext& frame);
  /// The last estimate moved to `pose` by the host (Filter::correct).
  void correct(const Eigen::VectorXd& pose);
  std::string name() const;
  /// The file it came from, or "built-in" for a statically registered plugin.
  std::string origin() const;
  std::string description() const;

 private:
  std::shared_ptr<LoadedModule> module_;
  const mocap_plugin_info* info_;
  FilterInterface* instance_;
  int dof_count_;
};

struct PluginListing {
  std::string name;
  std::string origin;
  std::string description;
};

class PluginLoader {
 public:
  explicit PluginLoader(std::vector<std::filesystem::path> dirs = default_plugin_dirs());
  ~PluginLoader();

  /// Loads (once) and checks the plugin; throws mocap::Error naming the file and the problem:
  /// not found (with the folders searched), not loadable (dlerror), no entry point, wrong
  /// ABI version, struct size, kind, name or build id, missing create/destroy.
  const mocap_plugin_info& info(const std::string& name_or_path);
  /// Creates an instance. The setup is checked for completeness; a failing create() is an
  /// error naming the plugin and its message.
  std::unique_ptr<FilterHandle> create(const std::string& name_or_path, const FilterSetup& setup);
  /// Every plugin found in the folders (and statically registered), loadable or not.
  std::vector<PluginListing> list();
  const std::vector<std::filesystem::path>& dirs() const { return dirs_; }

 private:
  struct Found {
    std::shared_ptr<LoadedModule> module;
    const mocap_plugin_info* info;
  };
  Found load(const std::string& name_or_path);
  std::vector<std::filesystem::path> dirs_;
  std::map<std::string, Found> cache_;
};

}  // namespace mocap
