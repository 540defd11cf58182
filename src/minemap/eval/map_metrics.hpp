#pragma once
// Scores an occupancy map against ground-truth geometry given as a signed distance
// (positive in free space, negative inside rock or an obstacle): the safety of its
// free space and the truth of its obstacles.

#include <Eigen/Core>
#include <cstdint>
#include <functional>

#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::eval {

struct OccupancyScore {
  std::uint64_t free_voxels = 0;
  std::uint64_t occupied_voxels = 0;
  // Free voxels wholly inside solid (centre deeper than half the voxel diagonal):
  // free space claimed where there is rock. The safety figure; should be 0.
  std::uint64_t free_in_solid = 0;
  // Free voxels a surface passes through (|distance| <= half diagonal).
  std::uint64_t free_on_surface = 0;
  // Occupied voxels wholly in free space: phantom obstacles.
  std::uint64_t occupied_in_free_space = 0;
  [[nodiscard]] double free_in_solid_fraction() const {
    return free_voxels ? static_cast<double>(free_in_solid) / static_cast<double>(free_voxels)
                       : 0.0;
  }
  [[nodiscard]] double phantom_fraction() const {
    return occupied_voxels
               ? static_cast<double>(occupied_in_free_space) / static_cast<double>(occupied_voxels)
               : 0.0;
  }
};

using SignedDistance = std::function<double(const Eigen::Vector3d& point_world)>;

// Visits every known voxel once (uncertain voxels are not counted).
[[nodiscard]] OccupancyScore score_occupancy(const occupancy::OccupancyMap& map,
                                             const SignedDistance& truth);

}  // namespace minemap::eval
