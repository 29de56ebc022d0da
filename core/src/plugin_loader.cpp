#include "mocap/plugin_loader.h"

#include "mocap/body_model.h"
#include "mocap/error.h"

#include <dlfcn.h>
#include <fmt/format.h>
#include <unistd.h>

#include <array>
#include <cstdlib>
#include <mutex>

#ifndef MOCAP_INSTALL_PLUGIN_DIR
#define MOCAP_INSTALL_PLUGIN_DIR "/usr/local/lib/mocap/plugins"
#endif

namespace mocap {

namespace {

std::vector<const mocap_plugin_info*>& static_registry() {
  static std::vector<const mocap_plugin_info*> registry;
  return registry;
}

std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}

const mocap_plugin_info* find_static(const std::string& name) {
  std::lock_guard lock(registry_mutex());
  for (const auto* info : static_registry())
    if (info && info->name && name == info->name) return info;
  return nullptr;
}

bool looks_like_path(const std::string& s) {
  return s.find('/') != std::string::npos || (s.size() > 3 && s.compare(s.size() - 3, 3, ".so") == 0);
}

}  // namespace

bool register_static_plugin(const mocap_plugin_info* info) {
  std::lock_guard lock(registry_mutex());
  static_registry().push_back(info);
  return true;
}

struct LoadedModule {
  std::string origin;  // path or "built-in"
  void* handle = nullptr;
  ~LoadedModule() {
    if (handle) ::dlclose(handle);
  }
};

std::vector<std::filesystem::path> default_plugin_dirs() {
  std::vector<std::filesystem::path> dirs;
  if (const char* env = std::getenv("MOCAP_PLUGIN_PATH")) {
    std::string s(env);
    std::size_t start = 0;
    while (start <= s.size()) {
      std::size_t end = s.find(':', start);
      if (end == std::string::npos) end = s.size();
      if (end > start) dirs.emplace_back(s.substr(start, end - start));
      start = end + 1;
    }
  }
  std::array<char, 4096> buf{};
  const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  if (n > 0) {
    std::filesystem::path exe(std::string(buf.data(), std::size_t(n)));
    dirs.push_back(exe.parent_path().parent_path() / "lib" / "mocap" / "plugins");
  }
  dirs.emplace_back(MOCAP_INSTALL_PLUGIN_DIR);
  return dirs;
}

PluginLoader::PluginLoader(std::vector<std::filesystem::path> dirs) : dirs_(std::move(dirs)) {}
PluginLoader::~PluginLoader() = default;

namespace {

void check_info(const mocap_plugin_info* info, const std::string& origin, const std::string& wanted_name) {
  if (!info)
    throw Error(fmt::format("{}: the entry point {}() returned no plugin info", origin, MOCAP_PLUGIN_ENTRY_SYMBOL));
  if (info->abi_version != MOCAP_PLUGIN_ABI_VERSION)
    throw Error(
        fmt::format("{}: plugin ABI version {} but this mocap speaks version {}; rebuild the plugin against mocap {}",
                    origin, info->abi_version, MOCAP_PLUGIN_ABI_VERSION, MOCAP_VERSION_STRING));
  if (info->struct_size != sizeof(mocap_plugin_info))
    throw Error(fmt::format("{}: plugin info struct has size {} but this mocap expects {}; rebuild the plugin", origin,
                            info->struct_size, sizeof(mocap_plugin_info)));
  if (info->kind != MOCAP_PLUGIN_KIND_FILTER)
    throw Error(fmt::format("{}: plugin is of kind {}, not a filter plugin (kind {})", origin, info->kind,
                            MOCAP_PLUGIN_KIND_FILTER));
  if (!info->name || !*info->name) throw Error(fmt::format("{}: plugin has no name", origin));
  if (!wanted_name.empty() && wanted_name != info->name)
    throw Error(fmt::format("{}: file holds plugin '{}', not '{}'", origin, info->name, wanted_name));
  if (!info->build_id || std::string(info->build_id) != MOCAP_BUILD_ID)
    throw Error(fmt::format("{}: plugin was built for '{}' but this program is '{}'; rebuild the plugin", origin,
                            info->build_id ? info->build_id : "(none)", MOCAP_BUILD_ID));
  if (!info->create || !info->destroy) throw Error(fmt::format("{}: plugin lacks create() or destroy()", origin));
}

}  // namespace

PluginLoader::Found PluginLoader::load(const std::string& name_or_path) {
  if (auto it = cache_.find(name_or_path); it != cache_.end()) return it->second;
  if (name_or_path.empty()) throw Error("no filter plugin named (empty name)");

  std::filesystem::path file;
  std::string wanted;
  if (looks_like_path(name_or_path)) {
    file = name_or_path;
    if (!std::filesystem::exists(file)) throw Error(fmt::format("{}: plugin file not found", file.string()));
  } else {
    if (const auto* info = find_static(name_or_path)) {
      check_info(info, fmt::format("built-in plugin '{}'", name_or_path), name_or_path);
      auto mod = std::make_shared<LoadedModule>();
      mod->origin = "built-in";
      return cache_[name_or_path] = Found{mod, info};
    }
    wanted = name_or_path;
    std::vector<std::string> tried;
    for (const auto& d : dirs_) {
      auto candidate = d / (name_or_path + ".so");
      tried.push_back(d.string());
      if (std::filesystem::exists(candidate)) {
        file = candidate;
        break;
      }
    }
    if (file.empty())
      throw Error(fmt::format("filter plugin '{}' not found: no {}.so in {} (set MOCAP_PLUGIN_PATH to add folders)",
                              name_or_path, name_or_path, fmt::join(tried, ", ")));
  }
  const std::string origin = file.string();
  ::dlerror();
  void* handle = ::dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* e = ::dlerror();
    throw Error(fmt::format("{}: cannot load the plugin: {}", origin, e ? e : "unknown dlopen error"));
  }
  auto mod = std::make_shared<LoadedModule>();
  mod->origin = origin;
  mod->handle = handle;
  ::dlerror();
  void* sym = ::dlsym(handle, MOCAP_PLUGIN_ENTRY_SYMBOL);
  if (const char* e = ::dlerror(); e || !sym)
    throw Error(fmt::format("{}: not a mocap plugin: no entry point {}() ({})", origin, MOCAP_PLUGIN_ENTRY_SYMBOL,
                            e ? e : "symbol is null"));
  auto entry = reinterpret_cast<mocap_plugin_entry_fn>(sym);
  const mocap_plugin_info* info = entry();
  check_info(info, origin, wanted);
  return cache_[name_or_path] = Found{mod, info};
}

const mocap_plugin_info& PluginLoader::info(const std::string& name_or_path) { return *load(name_or_path).info; }

std::unique_ptr<FilterHandle> PluginLoader::create(const std::string& name_or_path, const FilterSetup& setup) {
  Found f = load(name_or_path);
  if (!setup.body || !setup.shbm || !setup.options || !setup.log)
    throw Error(fmt::format("{}: incomplete filter setup (body, hierarchy, options and logger are required)",
                            f.module->origin));
  std::array<char, 2048> err{};
  void* instance = f.info->create(&setup, err.data(), err.size());
  if (!instance)
    throw Error(
        fmt::format("filter '{}' ({}): {}", f.info->name, f.module->origin, err[0] ? err.data() : "create() failed"));
  return std::make_unique<FilterHandle>(f.module, f.info, instance, setup.body->dof_count());
}

std::vector<PluginListing> PluginLoader::list() {
  std::vector<PluginListing> out;
  {
    std::lock_guard lock(registry_mutex());
    for (const auto* info : static_registry())
      out.push_back({info->name, "built-in", info->description ? info->description : ""});
  }
  for (const auto& d : dirs_) {
    std::error_code ec;
    if (!std::filesystem::is_directory(d, ec)) continue;
    for (const auto& e : std::filesystem::directory_iterator(d, ec)) {
      if (e.path().extension() != ".so") continue;
      try {
        const auto& info = this->info(e.path().string());
        out.push_back({info.name, e.path().string(), info.description ? info.description : ""});
      } catch (const Error& err) {
        out.push_back({e.path().stem().string(), e.path().string(), std::string("unusable: ") + err.what()});
      }
    }
  }
  return out;
}

FilterHandle::FilterHandle(std::shared_ptr<LoadedModule> module, const mocap_plugin_info* info, void* instance,
                           int dof_count)
    : module_(std::move(module)),
      info_(info),
      instance_(static_cast<FilterInterface*>(instance)),
      dof_count_(dof_count) {}

FilterHandle::~FilterHandle() {
  if (instance_) info_->destroy(instance_);
}

void FilterHandle::reset(const Eigen::VectorXd& initial_pose) {
  std::string err;
  if (!instance_->reset(initial_pose, err))
    throw Error(fmt::format("filter '{}' ({}): reset: {}", name(), origin(), err));
}

void FilterHandle::correct(const Eigen::VectorXd& pose) {
  std::string err;
  if (pose.size() != dof_count_)
    throw Error(fmt::format("filter '{}' ({}): correct: a pose of {} values for a body of {} DoFs", name(), origin(),
                            pose.size(), dof_count_));
  if (!instance_->correct(pose, err)) throw Error(fmt::format("filter '{}' ({}): correct: {}", name(), origin(), err));
}

Estimate FilterHandle::step(const FrameContext& frame) {
  std::string err;
  Estimate e;
  e.pose = Eigen::VectorXd::Zero(dof_count_);
  if (!instance_->step(frame, e, err))
    throw Error(fmt::format("filter '{}' ({}): frame {}: {}", name(), origin(), frame.frame, err));
  return e;
}

std::string FilterHandle::name() const { return info_->name; }
std::string FilterHandle::origin() const { return module_->origin; }
std::string FilterHandle::description() const { return info_->description ? info_->description : ""; }

}  // namespace mocap
