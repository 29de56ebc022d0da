// Counter-based random numbers (Random123's Philox4x64-10).
//
// A stream is named by (seed, frame, stage, particle): the numbers a particle draws in a given
// frame and stage of a filter are a pure function of those four, so a run gives the same
// numbers bit for bit on any number of threads and in any evaluation order. `stage` names the
// step of the filter (a layer, a model of the SHBM, resampling, ...); see rng_stage().
#pragma once

#include <Random123/philox.h>

#include <cmath>
#include <cstdint>
#include <numbers>

namespace mocap {

/// Stage identifiers: a kind of step and its index (layer or level).
enum class RngStep : std::uint32_t { Resample = 1, Propagate = 2, Crossover = 3, Init = 4, User = 100 };
constexpr std::uint64_t rng_stage(RngStep step, std::uint32_t index = 0) { return (std::uint64_t(step) << 32) | index; }

class Rng {
 public:
  Rng(std::uint64_t seed, std::uint64_t frame, std::uint64_t stage, std::uint64_t particle) {
    key_ = {{seed, 0x6d6f636170ull /* "mocap" */}};
    ctr_ = {{frame, stage, particle, 0}};
  }

  std::uint64_t next_u64() {
    if (used_ == 4) refill();
    return block_.v[used_++];
  }
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return double(next_u64() >> 11) * 0x1.0p-53; }
  /// Uniform integer in [0, n), n > 0 (rejection of the top remainder: unbiased).
  std::uint64_t below(std::uint64_t n) {
    const std::uint64_t limit = ~std::uint64_t(0) - (~std::uint64_t(0) % n);
    std::uint64_t x;
    do x = next_u64();
    while (x >= limit);
    return x % n;
  }
  /// Standard normal (Box-Muller; both values of a pair are used).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = (double(next_u64() >> 11) + 0.5) * 0x1.0p-53;  // (0, 1)
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * std::numbers::pi * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  using Philox = r123::Philox4x64;
  void refill() {
    block_ = Philox()(ctr_, key_);
    ctr_.v[3]++;
    used_ = 0;
  }
  Philox::key_type key_;
  Philox::ctr_type ctr_;
  Philox::ctr_type block_{};
  int used_ = 4;
  bool has_spare_ = false;
  double spare_ = 0;
};

}  // namespace mocap
