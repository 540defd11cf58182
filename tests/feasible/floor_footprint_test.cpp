// Floor grid, footprint test and heading grid on the analytic corridor.

#include <gtest/gtest.h>

#include <random>

#include "feasible/scene.hpp"
#include "minemap/feasible/domain.hpp"

namespace minemap::feasible {
namespace {

using test::corridor;

const FloorCell& cell_at(const FloorGrid& g, double x, double y) {
  const Eigen::Vector2i c = g.cell_of({x, y});
  return g.at(c.x(), c.y());
}

TEST(FloorGrid, FloorHeightsHeadroomAndReasons) {
  const occupancy::OccupancyMap map = corridor();
  io::VehicleConfig tall = test::small_vehicle();
  tall.height_m = 2.0;
  const FloorGrid g = build_floor_grid(map, tall);
  EXPECT_FLOAT_EQ(cell_at(g, 1.0, 0.0).floor_z, 0.0f);
  EXPECT_NEAR(cell_at(g, 1.0, 0.0).headroom_m, 2.5f, 1e-5);
  EXPECT_EQ(cell_at(g, 1.0, 0.0).status, CellStatus::kFeasible);
  EXPECT_NEAR(cell_at(g, 11.0, 0.0).floor_z, 0.25f, 1e-5);
  EXPECT_EQ(cell_at(g, 11.0, 0.0).status, CellStatus::kFeasible);   // on top of the step
  EXPECT_EQ(cell_at(g, 10.01, 0.0).status, CellStatus::kObstacle);  // its upper edge
  EXPECT_EQ(cell_at(g, 9.99, 0.0).status, CellStatus::kStep);       // its foot
  EXPECT_NEAR(cell_at(g, 9.99, 0.0).step_m, 0.25f, 1e-5);
  {
    // With the clearance to straddle it, the upper edge is a step (the riser is too high
    // for the wheels) rather than an obstacle; so is the foot.
    io::VehicleConfig high = tall;
    high.ground_clearance_m = 0.3;
    const FloorGrid h = build_floor_grid(map, high);
    EXPECT_EQ(cell_at(h, 10.01, 0.0).status, CellStatus::kStep);
    EXPECT_EQ(cell_at(h, 9.99, 0.0).status, CellStatus::kStep);
  }
  {
    // No footprint across the riser fits; one that ends short of its foot does.
    const io::VehicleConfig v = test::small_vehicle();
    const FloorGrid s = build_floor_grid(map, v);
    const FootprintChecker checker(s, v);
    const double half_length = 0.5 * v.length_m + v.margin_m;
    const double half_width = 0.5 * v.width_m + v.margin_m;
    EXPECT_TRUE(checker.fits({10.0 - half_length - 0.15, 0.0, 0.0}));
    for (int k = 0; k < 16; ++k) {
      const double heading = 2 * M_PI * k / 16;
      // Half the footprint's extent along x at this heading.
      const double reach =
          half_length * std::abs(std::cos(heading)) + half_width * std::abs(std::sin(heading));
      for (double x = 10.0 - reach + 0.01; x < 10.0 + reach; x += 0.05) {
        EXPECT_FALSE(checker.fits({x, 0.0, heading})) << x << " " << k;
      }
    }
  }
  EXPECT_NEAR(cell_at(g, 8.5, 0.0).headroom_m, 1.8f, 1e-5);
  EXPECT_EQ(cell_at(g, 8.5, 0.0).status, CellStatus::kHeadroom);  // 1.8 m < 2.0 + 0.1
  EXPECT_EQ(cell_at(g, 5.0, 1.5).status, CellStatus::kRock);
  EXPECT_EQ(cell_at(g, 1.0, 1.99).status, CellStatus::kFeasible);
  EXPECT_EQ(g.status(-100, -100), CellStatus::kUnknown);
  // A shorter vehicle passes under the low roof.
  const FloorGrid small = build_floor_grid(map, test::small_vehicle());
  EXPECT_EQ(cell_at(small, 8.5, 0.0).status, CellStatus::kFeasible);
}

// A 25 % ramp under a roof that follows it, 1.25 m above the floor: the small vehicle's box
// (1.2 m + 0.1 m margin) stands on the ramp's own floor and does not fit anywhere on it,
// although the roof lies 1.3 m or more above the local ground (the lowest floor within half
// the width, up the ramp's lower side) at most cells.
TEST(FloorGrid, HeadroomOnARampCountsFromTheRampsOwnFloor) {
  occupancy::OccupancyMap map;
  const float free = map.model().min, occupied = map.model().max;
  const auto floor_top = [](int x) { return x / 4; };  // first free voxel: 1 voxel per 4 cells
  const int gap = test::vox(1.25);
  for (int x = 0; x < test::vox(6.0); ++x) {
    for (int y = test::vox(-2.0) - 1; y <= test::vox(2.0); ++y) {
      const bool wall = y < test::vox(-2.0) || y >= test::vox(2.0);
      for (int z = -1; z <= floor_top(x) + gap; ++z) {
        const bool solid = wall || z < floor_top(x) || z == floor_top(x) + gap;
        map.set_log_odds({x, y, z}, solid ? occupied : free);
      }
    }
  }
  const io::VehicleConfig v = test::small_vehicle();
  const FloorGrid g = build_floor_grid(map, v);
  for (int k = 0; k < 80; ++k) {  // x from 1 to 5 m
    const double x = 1.0 + 0.05 * k;
    const FloorCell& c = cell_at(g, x, 0.0);
    ASSERT_TRUE(c.has_floor()) << x;
    EXPECT_NEAR(c.headroom_m, 1.25f, 1e-5) << x;
    EXPECT_EQ(c.status, CellStatus::kHeadroom) << x;
  }
  // A body 5 cm lower fits.
  io::VehicleConfig lower = v;
  lower.height_m -= 0.05;
  const FloorGrid fits = build_floor_grid(map, lower);
  EXPECT_EQ(cell_at(fits, 3.0, 0.0).status, CellStatus::kFeasible);
}

TEST(FloorGrid, UnobservedFloorIsUnknownNeverFeasible) {
  const occupancy::OccupancyMap map = corridor({.unobserved_floor_patch = true});
  const FloorGrid g = build_floor_grid(map, test::small_vehicle());
  EXPECT_EQ(cell_at(g, 2.5, 0.0).status, CellStatus::kUnknown);
  const FootprintChecker checker(g, test::small_vehicle());
  EXPECT_FALSE(checker.fits({2.5, 0.0, 0.0}));
  EXPECT_FALSE(checker.fits({2.5, 0.0, M_PI / 2}));
  // Asking for unknown-as-free does not invent a floor either.
  const FloorGrid relaxed = build_floor_grid(map, test::small_vehicle(), {.unknown_is_free = true});
  EXPECT_EQ(cell_at(relaxed, 2.5, 0.0).status, CellStatus::kUnknown);
}

// The footprint grown as the checker grows it (half a cell's diagonal and half a cell), as
// half length and half width.
Eigen::Vector2d grown_half_extents(const FloorGrid& g, const io::VehicleConfig& v) {
  const double grow = g.resolution_m * (std::sqrt(0.5) + 0.5);
  return {0.5 * v.length_m + v.margin_m + grow, 0.5 * v.width_m + v.margin_m + grow};
}

// Whether offset d from a pose's centre lies in the footprint along heading axis `axis`.
bool in_footprint(const Eigen::Vector2d& d, const Eigen::Vector2d& axis,
                  const Eigen::Vector2d& half) {
  return std::abs(d.dot(axis)) <= half.x() &&
         std::abs(axis.x() * d.y() - axis.y() * d.x()) <= half.y();
}

// Every cell whose centre lies in the grown footprint, by enumeration.
bool brute_force_fits(const FloorGrid& g, const io::VehicleConfig& v, const Pose2& p) {
  const Eigen::Vector2d half = grown_half_extents(g, v);
  const Eigen::Vector2d axis(std::cos(p.heading_rad), std::sin(p.heading_rad));
  const Eigen::Vector2i lo = g.cell_of({p.x - 6, p.y - 6}), hi = g.cell_of({p.x + 6, p.y + 6});
  for (int iy = lo.y(); iy <= hi.y(); ++iy) {
    for (int ix = lo.x(); ix <= hi.x(); ++ix) {
      if (g.status(ix, iy) != CellStatus::kFeasible &&
          in_footprint(g.center(ix, iy) - Eigen::Vector2d(p.x, p.y), axis, half)) {
        return false;
      }
    }
  }
  return true;
}

TEST(Footprint, EqualsBruteForceOnRandomPoses) {
  const occupancy::OccupancyMap map = corridor({.unobserved_floor_patch = true});
  for (const io::VehicleConfig& v : {test::small_vehicle(), test::wide_vehicle()}) {
    const FloorGrid g = build_floor_grid(map, v);
    const FootprintChecker checker(g, v);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> x(-0.5, 12.5), y(-2.5, 2.5), h(-M_PI, M_PI);
    int fits = 0;
    for (int i = 0; i < 4000; ++i) {
      const Pose2 p{x(rng), y(rng), h(rng)};
      const bool expected = brute_force_fits(g, v, p);
      ASSERT_EQ(checker.fits(p), expected)
          << v.name << " at " << p.x << "," << p.y << "," << p.heading_rad;
      fits += expected;
    }
    EXPECT_GT(fits, 3) << v.name;
  }
}

// The heading grid settles most cells from the centre's distance alone (none fits when an
// infeasible cell lies within the half width, all when none lies within the circumradius):
// every cell's mask equals the brute-force fit at each heading.
TEST(Footprint, HeadingMasksEqualBruteForceAtEveryCellAndHeading) {
  const occupancy::OccupancyMap map = corridor({.unobserved_floor_patch = true});
  for (const io::VehicleConfig& v : {test::small_vehicle(), test::wide_vehicle()}) {
    const FloorGrid g = build_floor_grid(map, v);
    const FootprintChecker checker(g, v);
    const HeadingGrid hg = compute_heading_grid(checker, 16);
    const Eigen::Vector2d half = grown_half_extents(g, v);
    const int reach = static_cast<int>(std::ceil(half.norm() / g.resolution_m)) + 1;
    int cells_fitting = 0, cells_some = 0;
    for (int iy = 0; iy < g.ny; ++iy) {
      for (int ix = 0; ix < g.nx; ++ix) {
        // The infeasible cells near the centre (beyond the grid: unknown), then each heading.
        std::vector<Eigen::Vector2d> blocked;
        for (int y = iy - reach; y <= iy + reach; ++y) {
          for (int x = ix - reach; x <= ix + reach; ++x) {
            if (g.status(x, y) != CellStatus::kFeasible) blocked.push_back(g.center(x, y));
          }
        }
        const Eigen::Vector2d c = g.center(ix, iy);
        std::uint32_t expected = 0;
        for (int k = 0; k < 16; ++k) {
          const Eigen::Vector2d axis(std::cos(hg.heading(k)), std::sin(hg.heading(k)));
          const bool hit = std::any_of(blocked.begin(), blocked.end(), [&](const auto& b) {
            return in_footprint(b - c, axis, half);
          });
          if (!hit) expected |= 1u << k;
        }
        ASSERT_EQ(hg.masks[static_cast<std::size_t>(iy) * static_cast<std::size_t>(g.nx) +
                           static_cast<std::size_t>(ix)],
                  expected)
            << v.name << " at cell " << ix << "," << iy;
        cells_fitting += expected == 0xffffu;
        cells_some += expected != 0 && expected != 0xffffu;
      }
    }
    // Both shortcuts and the per-heading tests are exercised.
    EXPECT_GT(cells_some, 0) << v.name;
    if (v.name == test::small_vehicle().name) {
      EXPECT_GT(cells_fitting, 0);
    }
  }
}

TEST(Footprint, TheNarrowSectionPassesTheSmallVehicleAndStopsTheWideOne) {
  const occupancy::OccupancyMap map = corridor();
  const FeasibleDomain small(map, test::small_vehicle());
  const FeasibleDomain wide(map, test::wide_vehicle());
  EXPECT_TRUE(small.checker().fits({5.0, 0.0, 0.0}));
  EXPECT_FALSE(wide.checker().fits({5.0, 0.0, 0.0}));
  EXPECT_FALSE(wide.checker().fits({5.0, 0.0, M_PI / 2}));
  EXPECT_TRUE(wide.checker().fits({2.0, 0.0, 0.0}));
  EXPECT_TRUE(wide.checker().fits({2.0, 0.0, M_PI / 2}));   // 3.4 m + margins across 4 m
  EXPECT_FALSE(wide.checker().fits({2.0, 0.0, M_PI / 4}));  // its corners hit the walls
  // Heading grid agrees with the checker and with the symmetry of the box.
  const HeadingGrid& hg = wide.headings();
  const Eigen::Vector2i c = wide.floor().cell_of({2.0, 0.0});
  const std::uint32_t mask = hg.masks[static_cast<std::size_t>(c.y()) * wide.floor().nx + c.x()];
  EXPECT_TRUE(mask & 1u);
  EXPECT_TRUE(mask & (1u << 8));
  EXPECT_TRUE(mask & (1u << 4));
  EXPECT_FALSE(mask & (1u << 2));
  EXPECT_GT(small.headings().cells_with_any_heading(), wide.headings().cells_with_any_heading());
  // A centred small vehicle in the 2 m gap: from its side (y = 0.4) to the centre of the
  // first rock cell (y = 1.025).
  EXPECT_NEAR(small.checker().clearance({5.0, 0.0, 0.0}), 0.625, 1e-9);
}

}  // namespace
}  // namespace minemap::feasible
