#pragma once
// An analytic corridor for the feasible-domain tests, voxel by voxel at 0.05 m: floor at
// z = 0, roof at 2.5 m, walls at y = +-2 m, x from 0 to 12 m, with a narrow section, a
// low roof, a step, and (optionally) a patch of floor never observed.

#include "minemap/io/vehicle_config.hpp"
#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::feasible::test {

inline constexpr double kRes = 0.05;

struct CorridorOptions {
  bool unobserved_floor_patch = false;  // floor at x in [2, 3) m never seen
};

// Voxel index of a coordinate in metres.
inline int vox(double m) { return static_cast<int>(std::floor(m / kRes + 1e-9)); }

inline occupancy::OccupancyMap corridor(CorridorOptions options = {}) {
  occupancy::OccupancyMap map;
  const float free = map.model().min, occupied = map.model().max;
  for (int x = vox(0.0); x < vox(12.0); ++x) {
    const double xm = (x + 0.5) * kRes;
    const bool narrow = xm >= 4.0 && xm < 6.0;
    const bool low_roof = xm >= 8.0 && xm < 9.0;
    const bool step = xm >= 10.0;
    for (int y = vox(-2.0) - 1; y <= vox(2.0); ++y) {
      const double ym = (y + 0.5) * kRes;
      const bool wall = y < vox(-2.0) || y >= vox(2.0) || (narrow && (ym < -1.0 || ym >= 1.0));
      const int floor_top = step ? vox(0.25) : 0;  // first free voxel
      for (int z = -1; z <= vox(2.5); ++z) {
        const double zm = (z + 0.5) * kRes;
        bool solid = wall || z < floor_top || z == vox(2.5) || (low_roof && zm >= 1.8);
        if (options.unobserved_floor_patch && xm >= 2.0 && xm < 3.0 && z == -1 && !wall) continue;
        map.set_log_odds({x, y, z}, solid ? occupied : free);
      }
    }
  }
  return map;
}

inline io::VehicleConfig small_vehicle() {
  io::VehicleConfig v;
  v.name = "small";
  v.length_m = 1.0;
  v.width_m = 0.8;
  v.height_m = 1.2;
  v.margin_m = 0.1;
  v.ground_clearance_m = 0.1;
  v.max_slope_deg = 15;
  v.max_step_m = 0.15;
  v.min_turning_radius_m = 0.0;
  return v;
}

inline io::VehicleConfig wide_vehicle() {
  io::VehicleConfig v = small_vehicle();
  v.name = "wide";
  v.length_m = 3.4;
  v.width_m = 2.4;
  v.height_m = 1.0;
  v.min_turning_radius_m = 3.0;
  return v;
}

}  // namespace minemap::feasible::test
