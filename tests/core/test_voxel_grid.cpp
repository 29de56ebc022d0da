// Voxel grid: index mapping and span operations against a plain boolean array.
#include "mocap/error.h"
#include "mocap/voxel_grid.h"

#include <doctest/doctest.h>

#include <vector>

TEST_CASE("world / voxel index mapping") {
  const mocap::VoxelGrid g = mocap::VoxelGrid::covering({-1.5, -1.5, 0}, {1.5, 1.5, 2}, 0.02);
  CHECK(g.dims() == Eigen::Vector3i(150, 150, 100));
  CHECK(g.words_per_row() == 2);
  const Eigen::Vector3d c = g.centre(10, 20, 30);
  CHECK(c.x() == doctest::Approx(-1.5 + 10.5 * 0.02));
  CHECK(*g.index_of(c) == Eigen::Vector3i(10, 20, 30));
  CHECK_FALSE(g.index_of({0, 0, 2.01}).has_value());
  CHECK_FALSE(g.index_of({-1.6, 0, 1}).has_value());
}

TEST_CASE("spans agree with a plain boolean grid") {
  mocap::VoxelGrid g({0, 0, 0}, 0.01, {7, 5, 200});
  std::vector<char> plain(7 * 5 * 200, 0);
  auto at = [&](int x, int y, int z) -> char& { return plain[std::size_t((y * 7 + x) * 200 + z)]; };
  unsigned seed = 1;
  auto rnd = [&](int n) {
    seed = seed * 1103515245u + 12345u;
    return int((seed >> 8) % unsigned(n));
  };
  for (int k = 0; k < 300; ++k) {
    const int x = rnd(7), y = rnd(5), a = rnd(200), b = rnd(200);
    const int z0 = std::min(a, b), z1 = std::max(a, b);
    if (k % 3) {
      g.set_span(x, y, z0, z1);
      for (int z = z0; z <= z1; ++z) at(x, y, z) = 1;
    } else {
      g.set(x, y, a, false);
      at(x, y, a) = 0;
    }
  }
  std::int64_t total = 0;
  for (int x = 0; x < 7; ++x)
    for (int y = 0; y < 5; ++y)
      for (int z = 0; z < 200; ++z) {
        CHECK(g.get(x, y, z) == bool(at(x, y, z)));
        total += at(x, y, z);
      }
  CHECK(g.count() == total);
  for (int k = 0; k < 200; ++k) {
    const int x = rnd(7), y = rnd(5), a = rnd(200), b = rnd(200);
    const int z0 = std::min(a, b), z1 = std::max(a, b);
    int n = 0;
    for (int z = z0; z <= z1; ++z) n += at(x, y, z);
    CHECK(g.count_span(x, y, z0, z1) == n);
  }
}

TEST_CASE("a grid of zero size or a non-positive voxel is refused") {
  CHECK_THROWS_AS(mocap::VoxelGrid({0, 0, 0}, 0.0, {10, 10, 10}), mocap::Error);
  CHECK_THROWS_AS(mocap::VoxelGrid({0, 0, 0}, 0.01, {0, 10, 10}), mocap::Error);
  CHECK_THROWS_AS(mocap::VoxelGrid::covering({0, 0, 0}, {1, 0, 1}, 0.02), mocap::Error);
}
