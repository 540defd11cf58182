#include <gtest/gtest.h>

#include <random>

#include "minemap/core/error.hpp"
#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::occupancy {
namespace {

// A map with random values in a 40^3 region around the origin: unknown, free, uncertain,
// occupied, with uniform patches so that pruning has work to do.
OccupancyMap random_map(unsigned seed) {
  OccupancyConfig config;
  config.free_threshold = 0.35;
  config.occupied_threshold = 0.65;
  OccupancyMap map(config);
  const LogOddsModel& m = map.model();
  std::mt19937 rng(seed);
  const float values[4] = {m.min, m.max, 0.1f, m.miss};
  for (int z = -20; z < 20; ++z) {
    for (int y = -20; y < 20; ++y) {
      for (int x = -20; x < 20; ++x) {
        if (x < -12) {
          map.set_log_odds({x, y, z}, m.min);  // uniform free
        } else if (rng() % 3 != 0) {
          map.set_log_odds({x, y, z}, values[rng() % 4]);
        }
      }
    }
  }
  return map;
}

BoxCounts brute_force(const OccupancyMap& map,
                      const std::function<bool(const Eigen::Vector3d&)>& inside) {
  BoxCounts c;
  for (int z = -30; z < 30; ++z) {
    for (int y = -30; y < 30; ++y) {
      for (int x = -30; x < 30; ++x) {
        const VoxelKey k{x, y, z};
        if (!inside(center_of(k, map.resolution()))) continue;
        const VoxelState s = map.state(k);
        (s == VoxelState::kFree       ? c.free
         : s == VoxelState::kOccupied ? c.occupied
                                      : c.unknown) += 1;
      }
    }
  }
  return c;
}

TEST(BoxQueries, AxisAlignedMatchesBruteForce) {
  const OccupancyMap map = random_map(1);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.4, 1.4);
  for (int trial = 0; trial < 40; ++trial) {
    Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng));
    const Eigen::AlignedBox3d box(a.cwiseMin(b), a.cwiseMax(b));
    const BoxCounts expected =
        brute_force(map, [&](const Eigen::Vector3d& p) { return box.contains(p); });
    EXPECT_EQ(map.count_in_box(box), expected) << trial;
  }
  const Eigen::AlignedBox3d free_slab(Eigen::Vector3d(-0.95, -0.9, -0.9),
                                      Eigen::Vector3d(-0.7, 0.9, 0.9));
  EXPECT_TRUE(map.count_in_box(free_slab).all_free());
  EXPECT_FALSE(map.count_in_box(free_slab).any_occupied());
  const Eigen::AlignedBox3d outside(Eigen::Vector3d(5, 5, 5), Eigen::Vector3d(6, 6, 6));
  EXPECT_DOUBLE_EQ(map.count_in_box(outside).unknown_fraction(), 1.0);
}

TEST(BoxQueries, OrientedMatchesBruteForce) {
  const OccupancyMap map = random_map(3);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    const OrientedBox box{
        Rigid3d(q, Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.5),
        Eigen::Vector3d(0.1 + 0.3 * std::abs(u(rng)), 0.1 + 0.3 * std::abs(u(rng)), 0.2)};
    const Rigid3d box_from_world = box.world_from_box.inverse();
    const BoxCounts expected = brute_force(map, [&](const Eigen::Vector3d& p) {
      return ((box_from_world * p).cwiseAbs().array() <= box.half_extents_m.array() + 1e-9).all();
    });
    EXPECT_EQ(map.count_in_box(box), expected) << trial;
  }
  EXPECT_THROW((void)map.count_in_box(Eigen::AlignedBox3d(Eigen::Vector3d::Zero(),
                                                          Eigen::Vector3d::Constant(std::nan("")))),
               InputError);
}

TEST(MultiResolution, CoarseLevelsHoldTheMaximumOfTheirVoxels) {
  const OccupancyMap map = random_map(5);
  for (int level : {1, 2, 3, 4, 5}) {
    const int edge = 1 << level;
    for (int z = -32; z < 32; z += edge) {
      for (int x = -32; x < 32; x += edge) {
        const VoxelKey corner{x, 3 & ~(edge - 1), z};
        float expected = kUnknownLogOdds;
        for (int k = 0; k < edge * edge * edge; ++k) {
          const float v = map.log_odds(
              {corner.x + k % edge, corner.y + (k / edge) % edge, corner.z + k / (edge * edge)});
          if (is_known(v)) expected = is_known(expected) ? std::max(expected, v) : v;
        }
        ASSERT_EQ(map.log_odds_at_level({corner.x + edge - 1, corner.y, corner.z}, level), expected)
            << level;
      }
    }
  }
  EXPECT_THROW((void)map.log_odds_at_level({0, 0, 0}, 17), InputError);
}

TEST(Leaves, CoverEveryKnownVoxelOnceByStateAndWithinBoxes) {
  const OccupancyMap map = random_map(6);
  const MapStats stats = map.stats();
  std::uint64_t free = 0, occupied = 0;
  for (const Leaf& leaf : map.leaves(VoxelState::kFree)) {
    ASSERT_EQ(leaf.state, VoxelState::kFree);
    free += std::uint64_t{1} << (3 * leaf.level);
  }
  for (const Leaf& leaf : map.leaves(VoxelState::kOccupied))
    occupied += std::uint64_t{1} << (3 * leaf.level);
  EXPECT_EQ(free, stats.free_voxels);
  EXPECT_EQ(occupied, stats.occupied_voxels);
  EXPECT_EQ(map.leaves().size(), stats.leaves);
  bool pruned = false;
  for (const Leaf& leaf : map.leaves()) pruned |= leaf.level > 0;
  EXPECT_TRUE(pruned) << "the uniform free region should form coarse leaves";
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-0.31, -0.22, 0.013),
                                Eigen::Vector3d(0.207, 0.33, 0.41));
  std::size_t inside = 0;
  for (const Leaf& leaf : map.leaves()) {
    const Eigen::Vector3d lo = leaf.center(map.resolution()) -
                               Eigen::Vector3d::Constant(leaf.size_m(map.resolution()) / 2);
    if (Eigen::AlignedBox3d(lo, lo + Eigen::Vector3d::Constant(leaf.size_m(map.resolution())))
            .intersects(box))
      ++inside;
  }
  EXPECT_EQ(map.leaves(std::nullopt, box).size(), inside);
}

TEST(Pruning, CollapsesUniformChildrenAndKeepsEveryAnswer) {
  OccupancyMap map = random_map(7);
  const std::size_t before_bytes = map.memory_bytes();
  std::vector<std::pair<VoxelKey, float>> before;
  map.for_each_known_voxel([&](const VoxelKey& k, float v) { before.emplace_back(k, v); });
  map.prune();
  for (std::size_t b = 0; b < map.block_count(); ++b) {
    const BlockData data = map.block(b);
    for (const float* dense : data.dense) {
      if (!dense) continue;
      EXPECT_FALSE(
          std::all_of(dense, dense + kChildVoxels, [&](float v) { return v == dense[0]; }));
    }
  }
  for (const auto& [k, v] : before) ASSERT_EQ(map.log_odds(k), v);
  // Max-likelihood keeps each voxel's state and shrinks the map.
  std::vector<VoxelState> states;
  for (const auto& [k, v] : before) states.push_back(map.state(k));
  map.compress_max_likelihood();
  for (std::size_t i = 0; i < before.size(); ++i) ASSERT_EQ(map.state(before[i].first), states[i]);
  EXPECT_LE(map.memory_bytes(), before_bytes);
}

TEST(RayCast, FindsTheFirstOccupiedVoxelPastUnknownSpace) {
  OccupancyMap map;
  map.set_log_odds({10, 0, 0}, map.model().max);
  map.set_log_odds({14, 0, 0}, map.model().max);
  for (int x = 0; x < 5; ++x) map.set_log_odds({x, 0, 0}, map.model().min);
  const auto hit = map.cast_ray({0.01, 0.01, 0.01}, {1.0, 0.0, 0.0}, 2.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->key, (VoxelKey{10, 0, 0}));
  EXPECT_NEAR(hit->distance_m, 0.49, 1e-9);
  EXPECT_FALSE(map.cast_ray({0.01, 0.01, 0.01}, {1.0, 0.0, 0.0}, 0.4).has_value());
  EXPECT_FALSE(map.cast_ray({0.01, 0.01, 0.01}, {-1.0, 0.0, 0.0}, 2.0).has_value());
  EXPECT_THROW((void)map.cast_ray({0, 0, 0}, {0, 0, 0}, 1.0), InputError);
}

}  // namespace
}  // namespace minemap::occupancy
