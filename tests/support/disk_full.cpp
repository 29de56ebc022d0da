// LD_PRELOAD shim for the fault tests: after MOCAP_TEST_DISK_BYTES bytes written with fwrite()
// to files (not the standard streams), every further fwrite() fails with ENOSPC, as on a full
// disk. mocap writes every output file with fwrite (core/src/atomic_file.cpp).
#include <dlfcn.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>

// Exported whatever the build's default visibility (the project builds with -fvisibility=hidden).
extern "C" __attribute__((visibility("default"))) std::size_t fwrite(const void* data, std::size_t size, std::size_t n,
                                                                     std::FILE* f) {
  using Fn = std::size_t (*)(const void*, std::size_t, std::size_t, std::FILE*);
  static const Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "fwrite"));
  static const long budget =
      std::getenv("MOCAP_TEST_DISK_BYTES") ? std::atol(std::getenv("MOCAP_TEST_DISK_BYTES")) : -1;
  static std::atomic<long> used{0};
  if (budget >= 0 && f && fileno(f) > 2) {
    const long want = long(size * n);
    if (used.fetch_add(want) + want > budget) {
      errno = ENOSPC;
      return 0;
    }
  }
  return real(data, size, n, f);
}
