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

TEST_CASE("coarsening counts each 2 x 2 x 2 block voxel by voxel, odd sizes and every threshold") {
  // Odd dims in every axis (edge blocks hang over the grid), and nz across word boundaries:
  // 129 fine voxels = 3 words per row, 65 coarse = 2 words.
  for (const Eigen::Vector3i& dims :
       {Eigen::Vector3i(7, 5, 129), Eigen::Vector3i(4, 3, 64), Eigen::Vector3i(3, 1, 1)}) {
    mocap::VoxelGrid g({0.1, -0.2, 0.3}, 0.02, dims);
    unsigned seed = 7;
    auto rnd = [&](int n) {
      seed = seed * 1103515245u + 12345u;
      return int((seed >> 8) % unsigned(n));
    };
    // Dense, sparse and blocky regions, so that every count 0..8 occurs.
    for (int x = 0; x < g.nx(); ++x)
      for (int y = 0; y < g.ny(); ++y)
        for (int z = 0; z < g.nz(); ++z) {
          const int density = (z / 16) % 4;  // 0, 1/3, 2/3, all
          g.set(x, y, z, density == 3 || (density > 0 && rnd(3) < density));
        }
    for (int t = 1; t <= 8; ++t) {
      const mocap::VoxelGrid c = g.coarsened(t);
      REQUIRE(c.dims() == Eigen::Vector3i((dims.x() + 1) / 2, (dims.y() + 1) / 2, (dims.z() + 1) / 2));
      CHECK(c.voxel_size() == 0.04);
      CHECK(c.origin() == g.origin());
      std::int64_t expected_total = 0;
      bool all_equal = true;
      for (int X = 0; X < c.nx(); ++X)
        for (int Y = 0; Y < c.ny(); ++Y)
          for (int Z = 0; Z < c.nz(); ++Z) {
            int n = 0;
            for (int d = 0; d < 8; ++d) {
              const int x = 2 * X + (d & 1), y = 2 * Y + ((d >> 1) & 1), z = 2 * Z + (d >> 2);
              if (x < g.nx() && y < g.ny() && z < g.nz()) n += g.get(x, y, z);
            }
            all_equal = all_equal && c.get(X, Y, Z) == (n >= t);
            expected_total += n >= t;
          }
      CHECK(all_equal);
      CHECK(c.count() == expected_total);  // and nothing set in the rows' padding
    }
  }
  CHECK_THROWS_AS((void)mocap::VoxelGrid({0, 0, 0}, 0.01, {4, 4, 4}).coarsened(0), mocap::Error);
  CHECK_THROWS_AS((void)mocap::VoxelGrid({0, 0, 0}, 0.01, {4, 4, 4}).coarsened(9), mocap::Error);
}
