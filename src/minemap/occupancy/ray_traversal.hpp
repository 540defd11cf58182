#pragma once
// Exact 3D DDA (Amanatides and Woo, 1987): the voxels a segment passes through, in order.

#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "minemap/occupancy/voxel_key.hpp"

namespace minemap::occupancy {

// Calls visit(key) for every voxel the segment origin -> end passes through, from the
// origin's voxel up to but excluding the end's voxel (nothing when both share a voxel),
// as OctoMap's computeRayKeys does, including its tie rule (z, then y, before x). The walk
// takes exactly as many steps as the voxels are apart (Manhattan distance), so rounding
// cannot end it early (OctoMap's length test can drop the voxel before the end).
// visit returns false to stop early. Returns the number of voxels visited.
template <class Visit>
int traverse_segment(const Eigen::Vector3d& origin, const Eigen::Vector3d& end, double resolution,
                     Visit&& visit) {
  const double inverse = 1.0 / resolution;
  VoxelKey key = key_of(origin, inverse);
  const VoxelKey end_key = key_of(end, inverse);
  const Eigen::Vector3d direction = (end - origin).normalized();
  int steps = 0, step[3];
  double t_max[3], t_delta[3];
  for (int i = 0; i < 3; ++i) {
    steps += std::abs(end_key[i] - key[i]);
    step[i] = direction[i] > 0.0 ? 1 : direction[i] < 0.0 ? -1 : 0;
    if (step[i] != 0) {
      const double border = (key[i] + (step[i] > 0 ? 1.0 : 0.0)) * resolution;
      t_max[i] = (border - origin[i]) / direction[i];
      t_delta[i] = resolution / std::abs(direction[i]);
    } else {
      t_max[i] = std::numeric_limits<double>::max();
      t_delta[i] = std::numeric_limits<double>::max();
    }
  }
  for (int n = 0; n < steps; ++n) {
    if (!visit(key)) return n + 1;
    const int dim =
        t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    key[dim] += step[dim];
    t_max[dim] += t_delta[dim];
  }
  return steps;
}

}  // namespace minemap::occupancy
