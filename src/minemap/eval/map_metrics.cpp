#include "minemap/eval/map_metrics.hpp"

#include <cmath>

namespace minemap::eval {

OccupancyScore score_occupancy(const occupancy::OccupancyMap& map, const SignedDistance& truth) {
  const double resolution = map.resolution();
  const double half_diagonal = 0.5 * std::sqrt(3.0) * resolution;
  OccupancyScore score;
  map.for_each_known_voxel([&](const occupancy::VoxelKey& key, float log_odds) {
    const occupancy::VoxelState state = map.model().classify(log_odds);
    if (state == occupancy::VoxelState::kUnknown) return;
    const Eigen::Vector3d center =
        (Eigen::Vector3d(key.x, key.y, key.z) + Eigen::Vector3d::Constant(0.5)) * resolution;
    const double distance = truth(center);
    if (state == occupancy::VoxelState::kFree) {
      ++score.free_voxels;
      if (distance < -half_diagonal) {
        ++score.free_in_solid;
      } else if (distance <= half_diagonal) {
        ++score.free_on_surface;
      }
    } else {
      ++score.occupied_voxels;
      if (distance > half_diagonal) ++score.occupied_in_free_space;
    }
  });
  return score;
}

}  // namespace minemap::eval
