#pragma once
// Integer voxel coordinates: voxel (x, y, z) covers [x, x+1) * resolution along each axis.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <functional>

namespace minemap::occupancy {

struct VoxelKey {
  std::int32_t x = 0, y = 0, z = 0;
  friend bool operator==(const VoxelKey&, const VoxelKey&) = default;
  friend auto operator<=>(const VoxelKey&, const VoxelKey&) = default;
  [[nodiscard]] std::int32_t operator[](int axis) const {
    return axis == 0 ? x : axis == 1 ? y : z;
  }
  std::int32_t& operator[](int axis) { return axis == 0 ? x : axis == 1 ? y : z; }
};

// Voxel coordinates stay within +-2^23 (+-419 km at 0.05 m): blocks pack into 63 bits.
inline constexpr std::int64_t kMaxVoxelCoordinate = (std::int64_t{1} << 23) - 1;

// floor(v) for v whose floor fits 32 bits, without a libm call (the baseline x86-64 has no
// rounding instruction, and a scan takes millions of these).
[[nodiscard]] inline std::int32_t floor_to_int(double v) {
  const auto truncated = static_cast<std::int32_t>(v);
  return truncated - (static_cast<double>(truncated) > v ? 1 : 0);
}

[[nodiscard]] inline VoxelKey key_of(const Eigen::Vector3d& point, double inverse_resolution) {
  return {floor_to_int(point.x() * inverse_resolution),
          floor_to_int(point.y() * inverse_resolution),
          floor_to_int(point.z() * inverse_resolution)};
}

// True when the point is finite and its voxel lies inside the addressable range:
// floor(v) in [-max, max] is v in [-max, max + 1).
[[nodiscard]] inline bool in_map_range(const Eigen::Vector3d& point, double inverse_resolution) {
  constexpr auto lo = -static_cast<double>(kMaxVoxelCoordinate);
  constexpr auto hi = static_cast<double>(kMaxVoxelCoordinate + 1);
  const double x = point.x() * inverse_resolution, y = point.y() * inverse_resolution,
               z = point.z() * inverse_resolution;
  return x >= lo && x < hi && y >= lo && y < hi && z >= lo && z < hi;
}

[[nodiscard]] inline Eigen::Vector3d center_of(const VoxelKey& key, double resolution) {
  return {(key.x + 0.5) * resolution, (key.y + 0.5) * resolution, (key.z + 0.5) * resolution};
}

}  // namespace minemap::occupancy
