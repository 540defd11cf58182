#pragma once
// The free-space walk of a scan on its dense per-scan mark grid: many rays' exact DDAs
// (Amanatides-Woo, traverse_segment's tie rule) stepped side by side in SIMD lanes, so
// that the walks' independent dependency chains overlap.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "minemap/occupancy/voxel_key.hpp"

namespace minemap::occupancy {

// A box of voxels from lo, size[0] x size[1] x size[2], addressed x fastest, then y, then z.
struct GridBox {
  VoxelKey lo;
  std::array<std::size_t, 3> size{};
  [[nodiscard]] std::size_t cells() const { return size[0] * size[1] * size[2]; }
  // The linear index of a key, or the largest size_t outside the box.
  [[nodiscard]] std::size_t linear(const VoxelKey& k) const {
    const auto x = static_cast<std::size_t>(static_cast<std::int64_t>(k.x) - lo.x),
               y = static_cast<std::size_t>(static_cast<std::int64_t>(k.y) - lo.y),
               z = static_cast<std::size_t>(static_cast<std::int64_t>(k.z) - lo.z);
    if (x >= size[0] || y >= size[1] || z >= size[2])
      return std::numeric_limits<std::size_t>::max();
    return (z * size[1] + y) * size[0] + x;
  }
};

// One ray's walk on the grid's linear index: steps voxels from index, choosing the axis
// of the smallest t (x if strictly first, else y if before z, else z), as traverse_segment.
struct WalkStart {
  // The grid must hold the walk's voxels (a scan's grid holds every ray's voxels, with a
  // voxel of margin for rounding); an index outside [0, size) is not marked.
  std::uint64_t index = 0;
  std::int64_t steps = 0;
  double t[3] = {0, 0, 0}, t_delta[3] = {0, 0, 0};
  std::int64_t delta[3] = {0, 0, 0};  // index change of a step along each axis
};

// The walk of the segment origin -> end: traverse_segment's constants on the grid's index.
// The DDA from the origin's voxel takes exactly the Manhattan distance between the two
// voxels in steps, so the walk needs no key comparisons.
[[nodiscard]] inline WalkStart start_walk(const Eigen::Vector3d& origin, const Eigen::Vector3d& end,
                                          double resolution, const GridBox& grid) {
  const double inverse = 1.0 / resolution;
  const VoxelKey key = key_of(origin, inverse), end_key = key_of(end, inverse);
  const Eigen::Vector3d direction = (end - origin).normalized();
  const std::int64_t stride[3] = {1, static_cast<std::int64_t>(grid.size[0]),
                                  static_cast<std::int64_t>(grid.size[0] * grid.size[1])};
  WalkStart w;
  w.index = grid.linear(key);
  for (int i = 0; i < 3; ++i) {
    w.steps += std::abs(end_key[i] - key[i]);
    const int step = direction[i] > 0.0 ? 1 : direction[i] < 0.0 ? -1 : 0;
    w.delta[i] = step * stride[i];
    if (step != 0) {
      w.t[i] = ((key[i] + (step > 0 ? 1.0 : 0.0)) * resolution - origin[i]) / direction[i];
      w.t_delta[i] = resolution / std::abs(direction[i]);
    } else {
      w.t[i] = w.t_delta[i] = std::numeric_limits<double>::max();
    }
  }
  return w;
}

// Which kernel steps the lanes; kBest is the widest this CPU runs. All give the same marks.
enum class WalkKernel { kBest, kPortable, kAvx2, kAvx512 };
[[nodiscard]] bool supported(WalkKernel kernel);

// Bytes a mark grid holds beyond its cells.
inline constexpr std::size_t kWalkPadding = 1;

// Sets marks[i] from 0 to free_mark for every voxel i < size the walks visit; other
// values stay. marks must hold size + kWalkPadding bytes: marks[size] absorbs idle lanes and
// voxels outside the grid. Several threads may walk into the same grid at once (relaxed atomic
// bytes, marks only go 0 -> free_mark), so the result does not depend on the schedule.
// Throws std::invalid_argument for a kernel this CPU does not run.
void walk_free(const WalkStart* walks, std::size_t count, std::uint8_t* marks, std::size_t size,
               std::uint8_t free_mark, WalkKernel kernel = WalkKernel::kBest);

}  // namespace minemap::occupancy
