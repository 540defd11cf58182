#include "minemap/occupancy/ray_traversal.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>

namespace minemap::occupancy {
namespace {

std::vector<VoxelKey> dda(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double res) {
  std::vector<VoxelKey> keys;
  traverse_segment(a, b, res, [&](const VoxelKey& k) {
    keys.push_back(k);
    return true;
  });
  return keys;
}

// Brute force: every voxel whose cube the segment crosses over a positive length.
std::set<VoxelKey> crossed_voxels(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double res) {
  std::set<VoxelKey> out;
  const VoxelKey ka = key_of(a, 1 / res), kb = key_of(b, 1 / res);
  const Eigen::Vector3d d = b - a;
  for (int z = std::min(ka.z, kb.z) - 1; z <= std::max(ka.z, kb.z) + 1; ++z) {
    for (int y = std::min(ka.y, kb.y) - 1; y <= std::max(ka.y, kb.y) + 1; ++y) {
      for (int x = std::min(ka.x, kb.x) - 1; x <= std::max(ka.x, kb.x) + 1; ++x) {
        double t0 = 0.0, t1 = 1.0;
        const VoxelKey k{x, y, z};
        for (int i = 0; i < 3; ++i) {
          const double lo = k[i] * res, hi = (k[i] + 1) * res;
          if (d[i] == 0.0) {
            if (a[i] < lo || a[i] >= hi) t1 = -1.0;
            continue;
          }
          double ta = (lo - a[i]) / d[i], tb = (hi - a[i]) / d[i];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
        }
        if (t1 - t0 > 1e-9) out.insert(k);
      }
    }
  }
  return out;
}

TEST(RayTraversal, MatchesBruteForceOnRandomSegments) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double res = 0.05;
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng));
    const Eigen::Vector3d b = a + Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.6;
    const std::vector<VoxelKey> keys = dda(a, b, res);
    std::set<VoxelKey> expected = crossed_voxels(a, b, res);
    expected.erase(key_of(b, 1 / res));  // the end voxel is the obstacle, not free space
    const std::set<VoxelKey> got(keys.begin(), keys.end());
    ASSERT_EQ(got.size(), keys.size()) << "a voxel was visited twice";
    ASSERT_EQ(got, expected) << "trial " << trial;
    for (std::size_t i = 1; i < keys.size(); ++i) {  // consecutive voxels share a face
      const int steps = std::abs(keys[i].x - keys[i - 1].x) + std::abs(keys[i].y - keys[i - 1].y) +
                        std::abs(keys[i].z - keys[i - 1].z);
      ASSERT_EQ(steps, 1);
    }
  }
}

TEST(RayTraversal, AlongEachAxisVisitsEveryVoxelUpToTheEnd) {
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {1.0, -1.0}) {
      Eigen::Vector3d a = Eigen::Vector3d::Constant(0.025), b = a;
      b[axis] += sign * 1.0;  // 20 voxels away
      const std::vector<VoxelKey> keys = dda(a, b, 0.05);
      ASSERT_EQ(keys.size(), 20u);
      for (std::size_t i = 0; i < keys.size(); ++i)
        EXPECT_EQ(keys[i][axis], sign * static_cast<int>(i));
    }
  }
}

TEST(RayTraversal, ThroughVoxelCornersStaysFaceConnectedAndEnds) {
  // From a corner to a corner along the diagonal: every step crosses three faces at once.
  const std::vector<VoxelKey> keys = dda({0.0, 0.0, 0.0}, {0.5, 0.5, 0.5}, 0.05);
  ASSERT_FALSE(keys.empty());
  EXPECT_EQ(keys.front(), (VoxelKey{0, 0, 0}));
  for (std::size_t i = 1; i < keys.size(); ++i) {
    EXPECT_EQ(std::abs(keys[i].x - keys[i - 1].x) + std::abs(keys[i].y - keys[i - 1].y) +
                  std::abs(keys[i].z - keys[i - 1].z),
              1);
  }
  for (const VoxelKey& k : keys) {
    EXPECT_LE(std::max({k.x, k.y, k.z}) - std::min({k.x, k.y, k.z}), 1) << "left the diagonal";
    EXPECT_FALSE(k == (VoxelKey{10, 10, 10}));
  }
}

TEST(RayTraversal, ZeroLengthAndSameVoxelVisitNothing) {
  EXPECT_TRUE(dda({0.01, 0.01, 0.01}, {0.01, 0.01, 0.01}, 0.05).empty());
  EXPECT_TRUE(dda({0.01, 0.01, 0.01}, {0.04, 0.02, 0.03}, 0.05).empty());
}

TEST(RayTraversal, StopsWhenTheVisitorSaysSo) {
  int seen = 0;
  traverse_segment({0.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, 0.05,
                   [&](const VoxelKey&) { return ++seen < 3; });
  EXPECT_EQ(seen, 3);
}

}  // namespace
}  // namespace minemap::occupancy
