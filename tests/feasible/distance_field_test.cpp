// The distance field against a brute-force Euclidean search, and incremental updates
// against full rebuilds.

#include "minemap/feasible/distance_field.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "minemap/core/error.hpp"
#include "minemap/feasible/esdf_file.hpp"

namespace minemap::feasible {
namespace {

using occupancy::OccupancyMap;
using occupancy::VoxelState;

// A room of free voxels with random occupied and unknown voxels inside, one voxel of
// occupied wall around it, all within [lo, hi].
OccupancyMap random_room(unsigned seed, int lo, int hi, double occupied_share,
                         double unknown_share) {
  OccupancyMap map;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const float free = map.model().min, occupied = map.model().max;
  for (int z = lo; z <= hi; ++z) {
    for (int y = lo; y <= hi; ++y) {
      for (int x = lo; x <= hi; ++x) {
        const bool wall = x == lo || x == hi || y == lo || y == hi || z == lo || z == hi;
        const double r = u(rng);
        if (wall || r < occupied_share) {
          map.set_log_odds({x, y, z}, occupied);
        } else if (r >= occupied_share + unknown_share) {
          map.set_log_odds({x, y, z}, free);
        }
      }
    }
  }
  return map;
}

// Squared distance in voxels to the nearest obstacle voxel by exhaustive search.
std::int64_t brute_force(const OccupancyMap& map, const VoxelKey& k, int lo, int hi,
                         bool unknown_is_obstacle) {
  std::int64_t best = std::numeric_limits<std::int64_t>::max();
  for (int z = lo - 1; z <= hi + 1; ++z) {
    for (int y = lo - 1; y <= hi + 1; ++y) {
      for (int x = lo - 1; x <= hi + 1; ++x) {
        const VoxelState s = map.state(VoxelKey{x, y, z});
        const bool site = unknown_is_obstacle ? s != VoxelState::kFree : s == VoxelState::kOccupied;
        if (!site) continue;
        const std::int64_t dx = x - k.x, dy = y - k.y, dz = z - k.z;
        best = std::min(best, dx * dx + dy * dy + dz * dz);
      }
    }
  }
  return best;
}

void expect_brute_force(const OccupancyMap& map, const DistanceField& field, int lo, int hi,
                        bool unknown_is_obstacle) {
  const std::int64_t cap =
      static_cast<std::int64_t>(std::floor(field.config().max_distance_m / field.resolution()));
  int checked = 0;
  for (int z = lo; z <= hi; ++z) {
    for (int y = lo; y <= hi; ++y) {
      for (int x = lo; x <= hi; ++x) {
        const VoxelKey k{x, y, z};
        if (map.state(k) != VoxelState::kFree) continue;
        const std::int64_t expected = brute_force(map, k, lo, hi, unknown_is_obstacle);
        const auto got = field.squared_cells(k);
        ASSERT_TRUE(got.has_value());
        if (expected > cap * cap) {
          EXPECT_EQ(*got, DistanceField::kBeyond) << x << "," << y << "," << z;
        } else {
          ASSERT_EQ(*got, expected) << x << "," << y << "," << z;
          EXPECT_FLOAT_EQ(static_cast<float>(*field.voxel_distance(k)),
                          static_cast<float>(std::sqrt(static_cast<double>(expected)) * 0.05));
        }
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(DistanceField, EqualsBruteForceWithUnknownAsObstacle) {
  const OccupancyMap map = random_room(1, -10, 11, 0.01, 0.01);
  const DistanceField field(map, {0.5, true});
  expect_brute_force(map, field, -10, 11, true);
}

TEST(DistanceField, EqualsBruteForceWithUnknownNotObstacle) {
  const OccupancyMap map = random_room(2, -7, 16, 0.004, 0.05);
  const DistanceField field(map, {2.0, false});
  expect_brute_force(map, field, -7, 16, false);
}

TEST(DistanceField, CapsDistancesAndReportsObstacles) {
  const OccupancyMap map = random_room(3, 0, 40, 0.0, 0.0);
  const DistanceField field(map, {0.5, true});  // 10 voxels
  EXPECT_EQ(field.squared_cells({20, 20, 20}), DistanceField::kBeyond);
  EXPECT_DOUBLE_EQ(*field.voxel_distance({20, 20, 20}), 0.5);
  EXPECT_EQ(field.squared_cells({0, 5, 5}), DistanceField::kObstacle);
  EXPECT_EQ(field.squared_cells({3, 20, 20}), 9);
  EXPECT_EQ(field.squared_cells({-100, 0, 0}), DistanceField::kObstacle);  // unknown space
  // Gradient points away from the wall x = 0 and has unit slope there.
  const Eigen::Vector3d g = field.gradient(occupancy::center_of({4, 20, 20}, 0.05));
  EXPECT_NEAR(g.x(), 1.0, 1e-9);
  EXPECT_NEAR(g.y(), 0.0, 1e-9);
  EXPECT_NEAR(field.distance(occupancy::center_of({4, 20, 20}, 0.05)), 0.2, 1e-9);
}

TEST(DistanceField, IncrementalUpdatesEqualFullRebuilds) {
  // Dense obstacles, both unknown rules; then sparse ones, where many distances reach the cap
  // and a window one voxel short would show.
  for (const auto& [unknown_is_obstacle, share] :
       {std::pair{true, 0.003}, std::pair{false, 0.003}, std::pair{true, 0.0002}}) {
    OccupancyMap map = random_room(4, -10, 30, share, 0.0);
    DistanceField field(map, {0.6, unknown_is_obstacle});
    std::mt19937 rng(5);
    std::uniform_int_distribution<int> coordinate(-12, 34);
    std::uniform_int_distribution<int> value(0, 2);
    for (int step = 0; step < 12; ++step) {
      std::vector<VoxelKey> changed;
      const VoxelKey centre{coordinate(rng), coordinate(rng), coordinate(rng)};
      // Even steps: a cluster of changes, some outside the old map; odd steps: changes
      // scattered over the room, several on one line more than twice the cap apart.
      const bool scattered = step % 2 == 1;
      for (int i = 0; i < 60; ++i) {
        const VoxelKey k =
            scattered ? VoxelKey{coordinate(rng), i % 2 == 0 ? centre.y : coordinate(rng),
                                 i % 3 == 0 ? centre.z : coordinate(rng)}
                      : VoxelKey{centre.x + coordinate(rng) % 5, centre.y + coordinate(rng) % 5,
                                 centre.z + coordinate(rng) % 5};
        const int v = value(rng);
        map.set_log_odds(k, v == 0   ? map.model().min
                            : v == 1 ? map.model().max
                                     : occupancy::kUnknownLogOdds);
        changed.push_back(k);
      }
      if (step >= 10) {  // a slab of 7 200 voxels (the update sorts large change sets apart)
        for (int z = 0; z < 8; ++z) {
          for (int y = -5; y < 25; ++y) {
            for (int x = -5; x < 25; ++x) {
              map.set_log_odds({x, y, z},
                               step == 10 ? occupancy::kUnknownLogOdds : map.model().min);
              changed.push_back({x, y, z});
            }
          }
        }
      }
      field.update(map, changed);
      const DistanceField rebuilt(map, field.config());
      for (int z = -20; z <= 42; ++z) {
        for (int y = -20; y <= 42; ++y) {
          for (int x = -20; x <= 42; ++x) {
            const VoxelKey k{x, y, z};
            const auto a = field.squared_cells(k), b = rebuilt.squared_cells(k);
            if (map.state(k) == VoxelState::kFree) {
              ASSERT_EQ(a, b) << "step " << step << " at " << x << "," << y << "," << z;
            }
          }
        }
      }
    }
  }
}

// An obstacle appears and goes again at twice the cap from the centre, along each axis, with
// and without an obstacle at the centre: the voxel between them is at exactly the cap from
// the change (it must be updated) and from the centre (which the update must read).
TEST(DistanceField, IncrementalUpdatesReachExactlyTheCap) {
  constexpr int kCap = 10;  // 0.5 m at 0.05 m
  OccupancyMap map = random_room(6, -30, 30, 0.0, 0.0);
  const float occupied = map.model().max, free = map.model().min;
  DistanceField field(map, {0.5, true});
  for (int round = 0; round < 6; ++round) {
    const int axis = round % 3;
    const bool centre = round >= 3;
    if (round == 3) {
      map.set_log_odds({0, 0, 0}, occupied);
      const std::vector<VoxelKey> changed{{0, 0, 0}};
      field.update(map, changed);
    }
    for (const int sign : {-1, 1}) {
      VoxelKey k{0, 0, 0};
      k[axis] = sign * 2 * kCap;
      for (const float value : {occupied, free}) {
        map.set_log_odds(k, value);
        const std::vector<VoxelKey> changed{k};
        field.update(map, changed);
        const DistanceField rebuilt(map, field.config());
        VoxelKey between{0, 0, 0};
        between[axis] = sign * kCap;
        if (centre || value == occupied) {
          EXPECT_EQ(field.squared_cells(between), kCap * kCap);
        } else {
          EXPECT_EQ(field.squared_cells(between), DistanceField::kBeyond);
        }
        for (int z = -30; z <= 30; ++z) {
          for (int y = -30; y <= 30; ++y) {
            for (int x = -30; x <= 30; ++x) {
              const VoxelKey v{x, y, z};
              ASSERT_EQ(field.squared_cells(v), rebuilt.squared_cells(v))
                  << "axis " << axis << " at " << x << "," << y << "," << z;
            }
          }
        }
      }
    }
  }
}

}  // namespace
}  // namespace minemap::feasible

namespace minemap::feasible {
namespace {

TEST(DistanceFieldFile, RoundTripsAndRefusesCorruptFiles) {
  const occupancy::OccupancyMap map = random_room(6, 0, 20, 0.01, 0.01);
  const DistanceField field(map, {0.7, true});
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "minemap-esdf-test";
  std::filesystem::create_directories(dir);
  const auto file = dir / "field.esdf";
  save_distance_field(file, field);
  const DistanceField loaded = load_distance_field(file);
  ASSERT_EQ(loaded.block_count(), field.block_count());
  EXPECT_EQ(loaded.config().max_distance_m, 0.7);
  for (int z = -2; z <= 22; ++z) {
    for (int y = -2; y <= 22; ++y) {
      for (int x = -2; x <= 22; ++x)
        ASSERT_EQ(loaded.squared_cells({x, y, z}), field.squared_cells({x, y, z}));
    }
  }
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  bytes[bytes.size() / 2] ^= 0x5a;
  std::ofstream(dir / "corrupt.esdf", std::ios::binary) << bytes;
  std::ofstream(dir / "short.esdf", std::ios::binary) << bytes.substr(0, 30);
  for (const char* name : {"corrupt.esdf", "short.esdf", "missing.esdf"}) {
    try {
      (void)load_distance_field(dir / name);
      ADD_FAILURE() << name;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace minemap::feasible
