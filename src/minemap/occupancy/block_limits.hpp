#pragma once
// The block coordinates an occupancy map or distance field can hold: both pack each into 21 bits
// (the block index's key), so a file's block outside [-2^20, 2^20) would alias another block.

#include <cstdint>

#include "minemap/occupancy/voxel_key.hpp"

namespace minemap::occupancy {

inline constexpr std::int32_t kBlockCoordinateLimit = 1 << 20;

[[nodiscard]] inline bool storable_block(const VoxelKey& block) {
  for (int axis = 0; axis < 3; ++axis) {
    if (block[axis] < -kBlockCoordinateLimit || block[axis] >= kBlockCoordinateLimit) return false;
  }
  return true;
}

}  // namespace minemap::occupancy
