#pragma once
// The free-space walk of a scan on its dense per-scan mark grid: many rays' exact DDAs
// (Amanatides-Woo, traverse_segment's tie rule) stepped side by side in SIMD lanes, so
// that the walks' independent dependency chains overlap.

#include <cstddef>
#include <cstdint>

namespace minemap::occupancy {

// One ray's walk on the grid's linear index: steps voxels from index, choosing the axis
// of the smallest t (x if strictly first, else y if before z, else z), as traverse_segment.
struct WalkStart {
  std::uint64_t index = 0;  // may lie outside the grid (such voxels are not marked)
  std::int64_t steps = 0;
  double t[3] = {0, 0, 0}, t_delta[3] = {0, 0, 0};
  std::int64_t delta[3] = {0, 0, 0};  // index change of a step along each axis
};

// Sets marks[i] from 0 to free_mark for every voxel i < size the walks visit; other
// values stay. marks must hold size + 1 bytes: marks[size] absorbs idle lanes and voxels
// outside the grid. Several threads may walk into the same grid at once (relaxed atomic
// bytes, marks only go 0 -> free_mark), so the result does not depend on the schedule.
void walk_free(const WalkStart* walks, std::size_t count, std::uint8_t* marks, std::size_t size,
               std::uint8_t free_mark);

}  // namespace minemap::occupancy
