#include "minemap/occupancy/dense_walk.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <random>
#include <set>

#include "minemap/occupancy/occupancy_map.hpp"
#include "minemap/occupancy/ray_traversal.hpp"

namespace minemap::occupancy {
namespace {

constexpr double kRes = 0.05;

struct Segment {
  Eigen::Vector3d a, b;
};

// Random segments plus the edge cases: along each axis both ways, exactly through voxel
// corners (diagonals from a corner), starting on voxel faces, zero length, inside one voxel.
std::vector<Segment> segments(int random_count) {
  std::vector<Segment> out;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.8, 1.8);
  for (int i = 0; i < random_count; ++i) {
    out.push_back({{u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}});
  }
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {1.0, -1.0}) {
      Segment s{Eigen::Vector3d::Constant(0.025), Eigen::Vector3d::Constant(0.025)};
      s.b[axis] += sign * 1.5;
      out.push_back(s);
      s.a[axis] = s.b[axis] = 0.0;  // on a face, along the axis
      s.b[axis] = sign * 1.0;
      out.push_back(s);
    }
  }
  for (const Eigen::Vector3d& d : {Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(-1, 1, 1),
                                   Eigen::Vector3d(1, -1, -1), Eigen::Vector3d(1, 1, 0)}) {
    out.push_back({Eigen::Vector3d::Zero(), d * 0.5});  // corner to corner
    out.push_back({Eigen::Vector3d::Constant(-0.25), d * 0.5 - Eigen::Vector3d::Constant(0.25)});
  }
  out.push_back({{0.3, 0.3, 0.3}, {0.3, 0.3, 0.3}});        // zero length
  out.push_back({{0.01, 0.01, 0.01}, {0.04, 0.02, 0.03}});  // inside one voxel
  return out;
}

std::set<std::size_t> dda_cells(const std::vector<Segment>& segs, const GridBox& grid) {
  std::set<std::size_t> cells;
  for (const Segment& s : segs) {
    traverse_segment(s.a, s.b, kRes, [&](const VoxelKey& k) {
      cells.insert(grid.linear(k));
      return true;
    });
  }
  return cells;
}

TEST(DenseWalk, EveryKernelMarksExactlyTheVoxelsOfTraverseSegment) {
  GridBox grid{{-40, -40, -40}, {80, 80, 80}};
  for (const std::size_t count : {std::size_t{1}, std::size_t{3}, std::size_t{2000}}) {
    std::vector<Segment> segs = segments(static_cast<int>(count));
    if (count < 8) segs.resize(count);
    const std::set<std::size_t> expected = dda_cells(segs, grid);
    std::vector<WalkStart> walks;
    for (const Segment& s : segs) walks.push_back(start_walk(s.a, s.b, kRes, grid));
    for (WalkKernel kernel :
         {WalkKernel::kPortable, WalkKernel::kAvx2, WalkKernel::kAvx512, WalkKernel::kBest}) {
      if (!supported(kernel)) continue;
      std::vector<std::uint8_t> marks(grid.cells() + kWalkPadding, 0);
      marks[grid.linear({0, 0, 0})] = 2;  // marks already set stay as they are
      walk_free(walks.data(), walks.size(), marks.data(), grid.cells(), 1, kernel);
      std::set<std::size_t> got;
      for (std::size_t i = 0; i < grid.cells(); ++i) {
        if (marks[i] == 1) got.insert(i);
      }
      std::set<std::size_t> want = expected;
      want.erase(grid.linear({0, 0, 0}));
      EXPECT_EQ(got, want) << "kernel " << static_cast<int>(kernel) << ", " << count << " walks";
      EXPECT_EQ(marks[grid.linear({0, 0, 0})], 2);
    }
  }
}

// A scan on the dense grid updates exactly the voxels the exact DDA gives, once each:
// endpoints occupied, the voxels passed free unless an endpoint, rays beyond the range
// clipped to it, with any number of threads.
TEST(Integration, DenseScanUpdatesExactlyTheDdaVoxelsOnce) {
  OccupancyConfig config;
  config.max_range_m = 1.5;
  std::vector<Ray> rays;
  for (const Segment& s : segments(3000)) rays.push_back({s.a, s.b});
  std::set<VoxelKey> hits, passed;
  for (const Ray& r : rays) {
    const Eigen::Vector3d delta = r.end_world - r.origin_world;
    const double length = delta.norm();
    const bool hit = length <= config.max_range_m;
    const Eigen::Vector3d end =
        hit ? r.end_world : Eigen::Vector3d(r.origin_world + delta * (config.max_range_m / length));
    if (hit) hits.insert(key_of(end, 1.0 / kRes));
    traverse_segment(r.origin_world, end, kRes, [&](const VoxelKey& k) {
      passed.insert(k);
      return true;
    });
  }
  for (const int threads : {1, 2}) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    OccupancyMap map(config);
    const IntegrationStats stats = map.integrate_rays(rays);
    std::size_t known = 0;
    map.for_each_known_voxel([&](const VoxelKey& k, float value) {
      ++known;
      if (hits.count(k)) {
        ASSERT_EQ(value, map.model().hit);
      } else {
        ASSERT_TRUE(passed.count(k)) << k.x << " " << k.y << " " << k.z;
        ASSERT_EQ(value, map.model().miss);
      }
    });
    std::size_t free_count = 0;
    for (const VoxelKey& k : passed) free_count += hits.count(k) == 0;
    EXPECT_EQ(known, hits.size() + free_count);
    EXPECT_EQ(stats.voxels_hit, hits.size());
    EXPECT_EQ(stats.voxels_missed, free_count);
  }
}

}  // namespace
}  // namespace minemap::occupancy
