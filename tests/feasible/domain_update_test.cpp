// The feasible domain updated from the voxels that changed equals a new build after every
// step: the corridor of scene.hpp revealed slice by slice, as a vehicle driving into it sees
// it, with obstacles placed, floor carved away and patches forgotten on the way.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "minemap/feasible/domain.hpp"
#include "scene.hpp"

namespace minemap::feasible {
namespace {

using occupancy::OccupancyMap;
using occupancy::VoxelKey;
using test::vox;

struct Voxel {
  VoxelKey key;
  float value;
};

// The incremental domain against a new build: every cell of the new build's grid, and the
// incremental grid's slack beyond it unknown.
// Returns the number of cells where some heading fits.
std::size_t expect_equal(const FeasibleDomain& updated, const FeasibleDomain& rebuilt, int step) {
  const FloorGrid &a = updated.floor(), &b = rebuilt.floor();
  EXPECT_LE(a.x0, b.x0);
  EXPECT_LE(a.y0, b.y0);
  EXPECT_GE(a.x0 + a.nx, b.x0 + b.nx);
  EXPECT_GE(a.y0 + a.ny, b.y0 + b.ny);
  std::size_t feasible = 0;
  for (int iy = 0; iy < a.ny; ++iy) {
    for (int ix = 0; ix < a.nx; ++ix) {
      const FloorCell& ca = a.at(ix, iy);
      const std::uint32_t ma = updated.headings().masks[static_cast<std::size_t>(iy) * a.nx + ix];
      const int bx = ix + a.x0 - b.x0, by = iy + a.y0 - b.y0;
      if (!b.contains(bx, by)) {
        EXPECT_FALSE(ca.has_floor()) << "step " << step << " slack cell " << ix << "," << iy;
        EXPECT_EQ(ca.status, CellStatus::kUnknown);
        EXPECT_EQ(ma, 0u);
        if (::testing::Test::HasFailure()) return 0;
        continue;
      }
      const FloorCell& cb = b.at(bx, by);
      const std::uint32_t mb = rebuilt.headings().masks[static_cast<std::size_t>(by) * b.nx + bx];
      const std::string where =
          "step " + std::to_string(step) + " cell " + std::to_string(bx) + "," + std::to_string(by);
      EXPECT_EQ(ca.status, cb.status) << where;
      EXPECT_EQ(ca.has_floor(), cb.has_floor()) << where;
      if (cb.has_floor()) {
        EXPECT_EQ(ca.floor_z, cb.floor_z) << where;
        EXPECT_EQ(ca.headroom_m, cb.headroom_m) << where;
        EXPECT_EQ(ca.slope_deg, cb.slope_deg) << where;
        EXPECT_EQ(ca.step_m, cb.step_m) << where;
      }
      EXPECT_EQ(ma, mb) << where;
      EXPECT_EQ(updated.checker().cell_distance(ix, iy), rebuilt.checker().cell_distance(bx, by))
          << where;
      feasible += ma != 0;
      if (::testing::Test::HasFailure()) return feasible;
    }
  }
  return feasible;
}

TEST(FeasibleDomainUpdate, EqualsANewBuildAfterEveryStep) {
  const OccupancyMap corridor = test::corridor();
  std::vector<Voxel> voxels;
  corridor.for_each_known_voxel([&](const VoxelKey& k, float value) {
    voxels.push_back({k, value});
  });
  // Driving in along +x (the grid grows at its far end) and back from the far end along -x
  // (it grows at its origin: every cell moves).
  for (const bool backwards : {false, true}) {
    for (const io::VehicleConfig& vehicle : {test::small_vehicle(), test::wide_vehicle()}) {
      OccupancyMap map;
      const float free = map.model().min, occupied = map.model().max;
      std::vector<VoxelKey> changed;
      const auto set = [&](const VoxelKey& k, float value) {
        map.set_log_odds(k, value);
        changed.push_back(k);
      };
      const auto reveal = [&](double from_m, double to_m) {
        for (const Voxel& v : voxels) {
          if (v.key.x >= vox(from_m) && v.key.x < vox(to_m)) set(v.key, v.value);
        }
      };
      backwards ? reveal(9.0, 12.0) : reveal(0.0, 3.0);
      changed.clear();
      FeasibleDomain domain(map, vehicle);
      std::mt19937 rng(3);
      // Across the whole corridor for the small vehicle; along the walls for the wide one,
      // which fits only near the middle.
      const bool wide = vehicle.width_m > 2.0;
      std::uniform_int_distribution<int> along(vox(0.5), vox(2.5));
      std::uniform_int_distribution<int> across(vox(wide ? 1.5 : -1.8), vox(1.8) - 5);
      int step = 0;
      std::size_t feasible = 0;
      for (double x = 3.0; x < 12.0; x += 0.9, ++step) {
        if (backwards) {  // the map grows back along the corridor: [12 - x - 0.9, 12 - x)
          reveal(std::max(0.0, 12.0 - x - 0.9), 12.0 - x);
        } else {
          reveal(x, std::min(12.0, x + 0.9));  // the map grows along the corridor
        }
        domain.update(map, changed);
        changed.clear();
        feasible += expect_equal(domain, FeasibleDomain(map, vehicle), step);
        if (HasFailure()) return;
        // Then one change alone, whose reach the update must find.
        const int cx = along(rng) + (backwards ? vox(12.0 - x) : vox(x - 3.0));
        const int cy = wide && step % 2 == 0 ? -across(rng) - 5 : across(rng);
        switch (step % 4) {
          case 0:  // a crate on the floor
            for (int dz = 0; dz < 8; ++dz) {
              for (int d = 0; d < 9; ++d) set({cx + d % 3, cy + d / 3, dz}, occupied);
            }
            break;
          case 1:  // floor carved away (a hole seen into), then free below
            for (int d = 0; d < 16; ++d) set({cx + d % 4, cy + d / 4, -1}, free);
            break;
          case 2:  // a dip 0.15 m deep: the ground around it drops, its rim becomes obstacle
            for (int d = 0; d < 25; ++d) {
              for (int dz = -4; dz < 0; ++dz) {
                set({cx + d % 5, cy + d / 5, dz}, dz == -4 ? occupied : free);
              }
            }
            break;
          default:  // a patch of floor and air forgotten
            for (int dz = -1; dz < 4; ++dz) {
              for (int d = 0; d < 25; ++d)
                set({cx + d % 5, cy + d / 5, dz}, occupancy::kUnknownLogOdds);
            }
        }
        domain.update(map, changed);
        changed.clear();
        feasible += expect_equal(domain, FeasibleDomain(map, vehicle), step);
        if (HasFailure()) return;
      }
      EXPECT_GE(step, 9);
      EXPECT_GT(feasible, wide ? 100u : 1000u) << vehicle.name;  // fits compared, not only misses
    }
  }
}

}  // namespace
}  // namespace minemap::feasible
