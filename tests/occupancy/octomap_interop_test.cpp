#include "minemap/occupancy/octomap_interop.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "minemap/core/error.hpp"
#include "scenes.hpp"
#include "support/test_data.hpp"

namespace minemap::occupancy {
namespace {

constexpr int kOffset = 32768;

VoxelKey our_key(const octomap::OcTreeKey& k) {
  return {k[0] - kOffset, k[1] - kOffset, k[2] - kOffset};
}

// Calls visit(voxel, occupied) for every voxel of every leaf of the tree.
template <class Visit>
void for_each_octomap_voxel(const octomap::OcTree& tree, Visit&& visit) {
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const VoxelKey lo = our_key(it.getIndexKey());
    const int edge = 1 << (tree.getTreeDepth() - it.getDepth());
    const bool occupied = tree.isNodeOccupied(*it);
    for (int i = 0; i < edge * edge * edge; ++i) {
      visit(VoxelKey{lo.x + i % edge, lo.y + (i / edge) % edge, lo.z + i / (edge * edge)}, occupied,
            it->getLogOdds());
    }
  }
}

// The fraction of voxels known to either map that both classify the same.
double agreement(const OccupancyMap& ours, const octomap::OcTree& theirs, std::size_t& compared) {
  std::size_t same = 0, total = 0;
  for_each_octomap_voxel(theirs, [&](const VoxelKey& k, bool occupied, float) {
    ++total;
    const VoxelState s = ours.state(k);
    same += (s == VoxelState::kOccupied) == occupied && s != VoxelState::kUnknown;
  });
  ours.for_each_known_voxel([&](const VoxelKey& k, float) {
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(k.x + kOffset),
                                 static_cast<octomap::key_type>(k.y + kOffset),
                                 static_cast<octomap::key_type>(k.z + kOffset));
    if (!theirs.search(key)) ++total;  // known to us only: a disagreement
  });
  compared = total;
  return total == 0 ? 1.0 : static_cast<double>(same) / static_cast<double>(total);
}

TEST(OctomapAgreement, TunnelScanSequenceClassifiesAsInsertPointCloud) {
  OccupancyMap ours;
  octomap::OcTree theirs(0.05);
  const cloud::RayGrid rays(test::small_camera(160, 120));
  const Eigen::AlignedBox3d tunnel(Eigen::Vector3d(-5, -2.5, -1.5), Eigen::Vector3d(30, 2.5, 2.5));
  for (int i = 0; i < 6; ++i) {
    const Rigid3d pose =
        test::looking_along_x({0.5 * i, 0.3 * std::sin(i), 0.2}, 0.15 * std::cos(i));
    const cv::Mat depth = test::render_box_depth(tunnel, rays, pose);
    const PointCloud points = transformed(cloud::backproject(depth, rays), pose);
    ours.integrate_scan(points, pose.translation());
    octomap::Pointcloud scan;
    for (const Eigen::Vector3f& p : points.points) scan.push_back(p.x(), p.y(), p.z());
    const Eigen::Vector3d o = pose.translation();
    theirs.insertPointCloud(scan,
                            octomap::point3d(static_cast<float>(o.x()), static_cast<float>(o.y()),
                                             static_cast<float>(o.z())),
                            ours.config().max_range_m);
  }
  std::size_t compared = 0;
  const double fraction = agreement(ours, theirs, compared);
  std::cout << "agreement with liboctomap: " << fraction * 100.0 << " % of " << compared
            << " voxels\n";
  EXPECT_GE(fraction, 0.999);
  EXPECT_GT(compared, 100'000u);
}

TEST(OctomapInterop, Geb079ImportsWithTheSameLeavesAndClassification) {
  MINEMAP_REQUIRE_DATA(data, "octomap_fr079_corridor");
  octomap::OcTree original(data / "geb079.bt");
  const OccupancyMap map = read_octomap(data / "geb079.bt");
  EXPECT_EQ(map.resolution(), original.getResolution());
  std::size_t voxels = 0;
  for_each_octomap_voxel(original, [&](const VoxelKey& k, bool occupied, float) {
    ++voxels;
    ASSERT_EQ(map.state(k), occupied ? VoxelState::kOccupied : VoxelState::kFree);
  });
  const MapStats stats = map.stats();
  EXPECT_EQ(stats.free_voxels + stats.occupied_voxels, voxels);
  const std::unique_ptr<octomap::OcTree> back = to_octree(map);
  original.prune();
  EXPECT_EQ(back->getNumLeafNodes(), original.getNumLeafNodes());
  std::cout << "geb079.bt: " << original.getNumLeafNodes() << " leaves, " << voxels
            << " voxels, our memory " << map.memory_bytes() << " B vs OcTree::memoryUsage "
            << original.memoryUsage() << " B\n";
  // .bt round trip through a file, read back by liboctomap itself.
  const std::filesystem::path file = test::scratch_dir() / "geb079-again.bt";
  write_octomap_bt(file, map);
  octomap::OcTree reread(file.string());
  EXPECT_EQ(reread.getNumLeafNodes(), original.getNumLeafNodes());
  for_each_octomap_voxel(reread, [&](const VoxelKey& k, bool occupied, float) {
    ASSERT_EQ(map.state(k), occupied ? VoxelState::kOccupied : VoxelState::kFree);
  });
}

TEST(OctomapInterop, OtRoundTripKeepsExactProbabilities) {
  OccupancyMap map;
  const cloud::RayGrid rays(test::small_camera());
  const Eigen::AlignedBox3d room(Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(2, 1, 1));
  for (int i = 0; i < 3; ++i) {
    const Rigid3d pose = test::looking_along_x({0.1 * i, 0.0, 0.0}, 0.3 * i);
    map.integrate_depth(test::render_box_depth(room, rays, pose), rays, pose);
  }
  const std::filesystem::path file = test::scratch_dir() / "room.ot";
  write_octomap_ot(file, map);
  const OccupancyMap back = read_octomap(file);
  std::size_t n = 0;
  map.for_each_known_voxel([&](const VoxelKey& k, float v) {
    ASSERT_EQ(back.log_odds(k), v);
    ++n;
  });
  EXPECT_EQ(back.stats().free_voxels + back.stats().occupied_voxels + back.stats().uncertain_voxels,
            n);
  std::ofstream(file.parent_path() / "junk.bt")
      << "# Octomap OcTree binary file\nid OcTree\nsize 12\nres x\n";
  EXPECT_THROW((void)read_octomap(file.parent_path() / "junk.bt"), InputError);
  std::ofstream(file.parent_path() / "text.ot") << "hello\n";
  EXPECT_THROW((void)read_octomap(file.parent_path() / "text.ot"), InputError);
}

TEST(OctomapInterop, VoxelsBeyondOctomapsKeyRangeAreRefusedByName) {
  OccupancyMap map;
  map.set_log_odds({40000, 0, 0}, map.model().max);
  try {
    (void)to_octree(map);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("(40000, 0, 0)"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace minemap::occupancy
