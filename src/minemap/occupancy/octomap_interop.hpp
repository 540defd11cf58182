#pragma once
// OctoMap interop through liboctomap: our map to and from octomap::OcTree, and the .bt
// (max-likelihood) and .ot (full probability) files octovis and OctoMap's tools read.

#include <octomap/OcTree.h>

#include <filesystem>
#include <memory>

#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::occupancy {

// An OcTree with the same resolution, probabilities and voxel values, pruned. Throws
// InputError when a voxel lies beyond OctoMap's 16-bit key range.
[[nodiscard]] std::unique_ptr<octomap::OcTree> to_octree(const OccupancyMap& map);

// Our map holding every leaf of the tree at voxel resolution; the probabilities come from
// the tree, the free/occupied thresholds from its occupancy threshold, the rest from base.
[[nodiscard]] OccupancyMap from_octree(const octomap::OcTree& tree, OccupancyConfig base = {});

// .bt: max-likelihood, as OcTree::writeBinary. Written atomically.
void write_octomap_bt(const std::filesystem::path& file, const OccupancyMap& map);
// .ot: full probabilities, as OcTree::write. Written atomically.
void write_octomap_ot(const std::filesystem::path& file, const OccupancyMap& map);
// Reads a .bt or .ot file (by its content); throws InputError naming the file.
[[nodiscard]] OccupancyMap read_octomap(const std::filesystem::path& file,
                                        OccupancyConfig base = {});

// Any map file by its extension: .bt / .ot through read_octomap, anything else as .mmap.
[[nodiscard]] OccupancyMap read_map_file(const std::filesystem::path& file);

}  // namespace minemap::occupancy
