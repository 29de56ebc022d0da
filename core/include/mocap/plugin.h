// The plugin boundary. A filter plugin is a shared library exporting one C entry point,
//
//   extern "C" const mocap_plugin_info* mocap_plugin_entry(void);
//
// returning a plain struct that the loader checks field by field: ABI version, struct size,
// kind, name, and a build id (mocap version, compiler, C++ standard library) that must equal
// the host's, since C++ objects (Eigen vectors, std::string) cross the boundary. No exception
// crosses it: create() reports failure through an error buffer, and the instance it returns
// implements FilterInterface, whose methods catch everything the filter throws. Memory is
// freed by the side that allocated it (destroy() lives in the plugin).
//
// Write a plugin as:
//   class MyFilter final : public mocap::Filter { public: explicit MyFilter(const mocap::FilterSetup&); ... };
//   MOCAP_EXPORT_FILTER(MyFilter, "myfilter", "what it does")
// and build it with mocap_add_filter_plugin(myfilter SOURCES my_filter.cpp).
#pragma once

#include "mocap/filter.h"
#include "mocap/version.h"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

#define MOCAP_PLUGIN_ABI_VERSION 4u
#define MOCAP_PLUGIN_KIND_FILTER 1u
#define MOCAP_PLUGIN_ENTRY_SYMBOL "mocap_plugin_entry"

#define MOCAP_STRINGIFY_(x) #x
#define MOCAP_STRINGIFY(x) MOCAP_STRINGIFY_(x)
#if defined(__clang__)
#define MOCAP_COMPILER_ID "clang " MOCAP_STRINGIFY(__clang_major__)
#elif defined(__GNUC__)
#define MOCAP_COMPILER_ID "gcc " MOCAP_STRINGIFY(__GNUC__)
#else
#define MOCAP_COMPILER_ID "unknown-compiler"
#endif
#if defined(_GLIBCXX_RELEASE)
#define MOCAP_STDLIB_ID "libstdc++ " MOCAP_STRINGIFY(_GLIBCXX_RELEASE)
#elif defined(_LIBCPP_VERSION)
#define MOCAP_STDLIB_ID "libc++ " MOCAP_STRINGIFY(_LIBCPP_VERSION)
#else
#define MOCAP_STDLIB_ID "unknown-stdlib"
#endif
/// What must match between host and plugin for C++ objects to cross safely.
#define MOCAP_BUILD_ID "mocap " MOCAP_VERSION_STRING "; " MOCAP_COMPILER_ID "; " MOCAP_STDLIB_ID

extern "C" {
struct mocap_plugin_info {
  std::uint32_t abi_version;  // MOCAP_PLUGIN_ABI_VERSION
  std::uint32_t struct_size;  // sizeof(mocap_plugin_info)
  std::uint32_t kind;         // MOCAP_PLUGIN_KIND_FILTER
  const char* name;           // the name a run config selects it by
  const char* build_id;       // MOCAP_BUILD_ID as the plugin was compiled
  const char* description;
  /// Creates an instance from a const mocap::FilterSetup*; returns a mocap::FilterInterface*,
  /// or null with a message in `error` (always NUL-terminated).
  void* (*create)(const void* setup, char* error, std::size_t error_size);
  void (*destroy)(void* instance);
};
typedef const mocap_plugin_info* (*mocap_plugin_entry_fn)(void);
}

namespace mocap {

/// The boundary object; FilterHandle (plugin_loader.h) wraps it for the host.
class FilterInterface {
 public:
  virtual ~FilterInterface() = default;
  virtual bool reset(const Eigen::VectorXd& pose, std::string& error) noexcept = 0;
  virtual bool step(const FrameContext& frame, Estimate& out, std::string& error) noexcept = 0;
  virtual bool correct(const Eigen::VectorXd& pose, std::string& error) noexcept = 0;
};

/// In-tree plugins also register themselves here when compiled into a program (tests).
bool register_static_plugin(const mocap_plugin_info* info);

namespace detail {

inline void copy_message(char* dst, std::size_t n, const char* msg) {
  if (!dst || n == 0) return;
  std::strncpy(dst, msg, n - 1);
  dst[n - 1] = '\0';
}

template <class T>
class FilterAdapter final : public FilterInterface {
 public:
  explicit FilterAdapter(const FilterSetup& setup) : impl_(setup) {}
  bool reset(const Eigen::VectorXd& pose, std::string& error) noexcept override {
    return guard(error, [&] { impl_.reset(pose); });
  }
  bool correct(const Eigen::VectorXd& pose, std::string& error) noexcept override {
    return guard(error, [&] { impl_.correct(pose); });
  }
  // `out.pose` comes sized by the host and is filled without reallocation: what crosses the
  // boundary is freed by the side that allocated it.
  bool step(const FrameContext& frame, Estimate& out, std::string& error) noexcept override {
    return guard(error, [&] {
      Estimate e = impl_.step(frame);
      if (e.pose.size() != out.pose.size())
        throw std::length_error("the estimate has " + std::to_string(e.pose.size()) + " values, the body " +
                                std::to_string(out.pose.size()));
      out.pose = e.pose;
      out.evaluations = e.evaluations;
      out.best_log_weight = e.best_log_weight;
      out.degenerate = e.degenerate;
      out.limbs_moved = e.limbs_moved;
      out.note = e.note;
    });
  }

 private:
  template <class F>
  static bool guard(std::string& error, F&& f) noexcept {
    try {
      f();
      return true;
    } catch (const std::exception& e) {
      try {
        error = e.what();
      } catch (...) {
      }
    } catch (...) {
      try {
        error = "unknown exception";
      } catch (...) {
      }
    }
    return false;
  }
  T impl_;
};

template <class T>
void* create_filter(const void* setup, char* error, std::size_t error_size) noexcept {
  try {
    if (!setup) throw std::invalid_argument("no setup given");
    FilterInterface* f = new FilterAdapter<T>(*static_cast<const FilterSetup*>(setup));
    return f;
  } catch (const std::exception& e) {
    copy_message(error, error_size, e.what());
  } catch (...) {
    copy_message(error, error_size, "unknown exception");
  }
  return nullptr;
}

template <class T>
void destroy_filter(void* instance) noexcept {
  delete static_cast<FilterInterface*>(instance);
}

}  // namespace detail
}  // namespace mocap

#define MOCAP_PLUGIN_INFO_(Class, Name, Description)                                                    \
  static const mocap_plugin_info mocap_plugin_info_instance_ = {MOCAP_PLUGIN_ABI_VERSION,               \
                                                                sizeof(mocap_plugin_info),              \
                                                                MOCAP_PLUGIN_KIND_FILTER,               \
                                                                Name,                                   \
                                                                MOCAP_BUILD_ID,                         \
                                                                Description,                            \
                                                                &::mocap::detail::create_filter<Class>, \
                                                                &::mocap::detail::destroy_filter<Class>};

#if defined(MOCAP_PLUGIN_MODULE)
#define MOCAP_EXPORT_FILTER(Class, Name, Description)                                                   \
  namespace {                                                                                           \
  MOCAP_PLUGIN_INFO_(Class, Name, Description)                                                          \
  }                                                                                                     \
  extern "C" __attribute__((visibility("default"))) const mocap_plugin_info* mocap_plugin_entry(void) { \
    return &mocap_plugin_info_instance_;                                                                \
  }
#else
#define MOCAP_EXPORT_FILTER(Class, Name, Description)                \
  namespace {                                                        \
  MOCAP_PLUGIN_INFO_(Class, Name, Description)                       \
  [[maybe_unused]] const bool mocap_plugin_registered_ =             \
      ::mocap::register_static_plugin(&mocap_plugin_info_instance_); \
  }
#endif
