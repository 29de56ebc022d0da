// The counter-based generator: streams are pure functions of (seed, frame, stage, particle).
#include "mocap/rng.h"

#include <doctest/doctest.h>

#include <cmath>
#include <set>
#include <vector>

using mocap::Rng;

TEST_CASE("same key, same numbers; any key change, other numbers") {
  Rng a(7, 3, mocap::rng_stage(mocap::RngStep::Propagate, 1), 42);
  Rng b(7, 3, mocap::rng_stage(mocap::RngStep::Propagate, 1), 42);
  for (int i = 0; i < 100; ++i) CHECK(a.next_u64() == b.next_u64());
  std::set<std::uint64_t> firsts;
  for (std::uint64_t s : {7u, 8u})
    for (std::uint64_t f : {3u, 4u})
      for (std::uint64_t st : {1u, 2u})
        for (std::uint64_t p : {42u, 43u}) firsts.insert(Rng(s, f, st, p).next_u64());
  CHECK(firsts.size() == 16);
}

TEST_CASE("the order streams are drawn in does not matter") {
  std::vector<double> forward, backward(64);
  for (int p = 0; p < 64; ++p) forward.push_back(Rng(1, 0, 0, std::uint64_t(p)).normal());
  for (int p = 63; p >= 0; --p) backward[std::size_t(p)] = Rng(1, 0, 0, std::uint64_t(p)).normal();
  CHECK(forward == backward);
}

TEST_CASE("uniform, below and normal have the right moments") {
  Rng r(123, 0, 0, 0);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0, sn4 = 0;
  std::vector<int> bins(10, 0);
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    su += u;
    bins[std::size_t(r.below(10))]++;
    const double z = r.normal();
    sn += z;
    sn2 += z * z;
    sn4 += z * z * z * z;
  }
  CHECK(su / n == doctest::Approx(0.5).epsilon(0.01));
  for (int b : bins) CHECK(b == doctest::Approx(n / 10).epsilon(0.03));
  CHECK(std::abs(sn / n) < 0.01);
  CHECK(sn2 / n == doctest::Approx(1.0).epsilon(0.02));
  CHECK(sn4 / n == doctest::Approx(3.0).epsilon(0.05));  // Gaussian kurtosis
}
