#pragma once
// Ground-truth occupancy of a simulated world on a regular grid: each voxel is
// free, occupied (a surface or an obstacle inside it) or outside the roadway
// (rock). Stored in the sim module's own file format, see docs/sim.md.

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <vector>

#include "minemap/sim/world.hpp"

namespace minemap::sim {

struct OccupancyGrid {
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();  // min corner of voxel (0, 0, 0)
  double resolution_m = 0.1;
  Eigen::Vector3i size = Eigen::Vector3i::Zero();
  std::vector<VoxelState> states;  // x fastest, then y, then z

  [[nodiscard]] std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * static_cast<std::size_t>(size.y()) +
            static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(size.x()) +
           static_cast<std::size_t>(x);
  }
  [[nodiscard]] Eigen::Vector3d center(int x, int y, int z) const {
    return origin_m + resolution_m * (Eigen::Vector3d(x, y, z).array() + 0.5).matrix();
  }
  // The state of the voxel holding the point; nullopt outside the grid.
  [[nodiscard]] std::optional<VoxelState> state_at(const Eigen::Vector3d& point) const;
};

// The world's bounds padded by one voxel. Throws InputError when the grid would
// exceed max_voxels.
[[nodiscard]] OccupancyGrid ground_truth_occupancy(const World& world, double resolution_m,
                                                   std::size_t max_voxels = 1'000'000'000);

// Written atomically; run-length encoded.
void write_occupancy_grid(const std::filesystem::path& file, const OccupancyGrid& grid);
// Throws InputError naming the file for a bad header or truncated data.
[[nodiscard]] OccupancyGrid read_occupancy_grid(const std::filesystem::path& file);

}  // namespace minemap::sim
