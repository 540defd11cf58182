#include "minemap/occupancy/octomap_interop.hpp"

#include <fstream>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/occupancy/map_file.hpp"

namespace minemap::occupancy {

namespace {

// OctoMap's keys are voxel coordinates offset by 2^15.
constexpr std::int32_t kOctomapKeyOffset = 32768;

octomap::OcTreeKey octomap_key(const VoxelKey& k) {
  octomap::OcTreeKey key;
  for (int i = 0; i < 3; ++i) {
    const std::int32_t shifted = k[i] + kOctomapKeyOffset;
    if (shifted < 0 || shifted > 65535) {
      throw InputError("voxel (" + std::to_string(k.x) + ", " + std::to_string(k.y) + ", " +
                       std::to_string(k.z) + ") lies beyond OctoMap's key range (+-32768 voxels)");
    }
    key[i] = static_cast<octomap::key_type>(shifted);
  }
  return key;
}

}  // namespace

std::unique_ptr<octomap::OcTree> to_octree(const OccupancyMap& map) {
  const OccupancyConfig& c = map.config();
  auto tree = std::make_unique<octomap::OcTree>(c.resolution_m);
  tree->setProbHit(c.prob_hit);
  tree->setProbMiss(c.prob_miss);
  tree->setClampingThresMin(c.clamp_min);
  tree->setClampingThresMax(c.clamp_max);
  tree->setOccupancyThres(c.occupied_threshold);
  map.for_each_known_voxel(
      [&](const VoxelKey& k, float value) { tree->setNodeValue(octomap_key(k), value, true); });
  tree->updateInnerOccupancy();
  tree->prune();
  return tree;
}

OccupancyMap from_octree(const octomap::OcTree& tree, OccupancyConfig base) {
  base.resolution_m = tree.getResolution();
  base.prob_hit = tree.getProbHit();
  base.prob_miss = tree.getProbMiss();
  base.clamp_min = tree.getClampingThresMin();
  base.clamp_max = tree.getClampingThresMax();
  base.free_threshold = base.occupied_threshold = tree.getOccupancyThres();
  OccupancyMap map(base);
  const unsigned max_depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey key = it.getIndexKey();
    const VoxelKey lo{key[0] - kOctomapKeyOffset, key[1] - kOctomapKeyOffset,
                      key[2] - kOctomapKeyOffset};
    map.set_cube(lo, static_cast<int>(max_depth - it.getDepth()), it->getLogOdds());
  }
  return map;
}

void write_octomap_bt(const std::filesystem::path& file, const OccupancyMap& map) {
  const std::unique_ptr<octomap::OcTree> tree = to_octree(map);
  io::write_atomically(file, [&](std::ostream& out) {
    if (!tree->writeBinary(out))
      throw InputError(at_file(file, "liboctomap failed to write the .bt file"));
  });
}

void write_octomap_ot(const std::filesystem::path& file, const OccupancyMap& map) {
  const std::unique_ptr<octomap::OcTree> tree = to_octree(map);
  io::write_atomically(file, [&](std::ostream& out) {
    if (!tree->write(out))
      throw InputError(at_file(file, "liboctomap failed to write the .ot file"));
  });
}

OccupancyMap read_octomap(const std::filesystem::path& file, OccupancyConfig base) {
  if (!std::filesystem::is_regular_file(file)) throw InputError(at_file(file, "file not found"));
  std::ifstream in(file, std::ios::binary);
  std::string first_line;
  std::getline(in, first_line);
  in.seekg(0);
  if (first_line.rfind("# Octomap OcTree binary file", 0) == 0) {
    octomap::OcTree tree(0.1);
    if (!tree.readBinary(in)) throw InputError(at_file(file, "not a readable OctoMap .bt file"));
    return from_octree(tree, base);
  }
  if (first_line.rfind("# Octomap OcTree file", 0) == 0) {
    std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(in));
    auto* octree = dynamic_cast<octomap::OcTree*>(tree.get());
    if (!octree)
      throw InputError(at_file(file, "not a readable OctoMap .ot file holding an OcTree"));
    return from_octree(*octree, base);
  }
  throw InputError(at_file(file, "not an OctoMap file (no '# Octomap OcTree' header)"));
}

OccupancyMap read_map_file(const std::filesystem::path& file) {
  const auto extension = file.extension();
  return extension == ".bt" || extension == ".ot" ? read_octomap(file) : load_map(file);
}

}  // namespace minemap::occupancy
