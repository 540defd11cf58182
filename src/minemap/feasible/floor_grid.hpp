#pragma once
// The 2.5-D floor of an occupancy map at the map's resolution: for each column, the
// supported floor (an occupied voxel with free space above), its height, the free height
// above it, its slope and the step to its neighbours, and whether a given vehicle may
// stand on it — or why not.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "minemap/io/vehicle_config.hpp"
#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::feasible {

// Why a floor cell is not feasible; kFeasible when it is. The order is the order of checks.
enum class CellStatus : std::uint8_t {
  kFeasible,
  kRock,      // no free space in the column (inside a wall, pillar or rock)
  kUnknown,   // the floor was not observed (or the column not at all)
  kObstacle,  // the floor rises above the local ground into the body (above ground clearance)
  kStep,      // the floor differs from a neighbour's by more than the vehicle's step
  kSlope,     // steeper than the vehicle's maximum slope
  kHeadroom,  // less free height than the vehicle's height plus margin
};
inline constexpr int kCellStatusCount = 7;
[[nodiscard]] const char* to_string(CellStatus status);

struct FloorConfig {
  bool unknown_is_free = false;  // unknown voxels above the floor count as free (unsafe)
  // A free voxel counts as free for the vehicle only below this occupancy probability
  // (mixed evidence, as on thin cables, is unknown); 0.5: the map's own free threshold.
  double free_probability = 0.5;
  double slope_radius_m = 0.3;  // the slope is fitted over this radius or half the width
  // Throws InputError naming the value.
  void validate() const;
};

struct FloorCell {
  float floor_z = std::numeric_limits<float>::quiet_NaN();  // top of the floor voxel
  float headroom_m = 0.0f;                                  // free height above the floor
  float slope_deg = 0.0f;
  float step_m = 0.0f;  // largest height difference to an 8-neighbour with a floor
  // headroom_m counts from the floor; the feasibility test from the local ground (the
  // lowest floor within half the vehicle's width)
  CellStatus status = CellStatus::kUnknown;
  [[nodiscard]] bool has_floor() const { return !std::isnan(floor_z); }
};

struct FloorGrid {
  double resolution_m = 0.05;
  int x0 = 0, y0 = 0;  // voxel x, y of cell (0, 0)
  int nx = 0, ny = 0;
  std::vector<FloorCell> cells;  // x fastest

  [[nodiscard]] bool contains(int ix, int iy) const {
    return ix >= 0 && iy >= 0 && ix < nx && iy < ny;
  }
  [[nodiscard]] const FloorCell& at(int ix, int iy) const {
    return cells[static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx) +
                 static_cast<std::size_t>(ix)];
  }
  [[nodiscard]] FloorCell& at(int ix, int iy) {
    return cells[static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx) +
                 static_cast<std::size_t>(ix)];
  }
  // The cell holding a world point's x, y (may lie outside the grid).
  [[nodiscard]] Eigen::Vector2i cell_of(const Eigen::Vector2d& xy) const {
    return {occupancy::floor_to_int(xy.x() / resolution_m) - x0,
            occupancy::floor_to_int(xy.y() / resolution_m) - y0};
  }
  [[nodiscard]] Eigen::Vector2d center(int ix, int iy) const {
    return {(ix + x0 + 0.5) * resolution_m, (iy + y0 + 0.5) * resolution_m};
  }
  // Cells outside the grid are unknown.
  [[nodiscard]] CellStatus status(int ix, int iy) const {
    return contains(ix, iy) ? at(ix, iy).status : CellStatus::kUnknown;
  }
  [[nodiscard]] std::array<std::size_t, kCellStatusCount> counts() const;
};

// Copies a row-major array of old_nx x old_ny cells into one nx cells wide, old cell (ix, iy)
// landing on (ix, iy) + shift (a grid that grew; FloorBuilder::Update::shift).
template <class T>
void copy_shifted(const std::vector<T>& from, int old_nx, int old_ny, std::vector<T>& to, int nx,
                  const Eigen::Vector2i& shift) {
  for (int iy = 0; iy < old_ny; ++iy) {
    std::copy_n(from.begin() + static_cast<std::ptrdiff_t>(iy) * old_nx, old_nx,
                to.begin() + static_cast<std::ptrdiff_t>(iy + shift.y()) * nx + shift.x());
  }
}

// Throws InputError for a bad config.
[[nodiscard]] FloorGrid build_floor_grid(const occupancy::OccupancyMap& map,
                                         const io::VehicleConfig& vehicle, FloorConfig config = {});

// Builds a floor grid and keeps what its derivation needs (the local ground level) to update
// it from the voxels whose state changed, with the same result as a new build. The grid it
// updates grows with slack where the map grows: a cell beyond the map is unknown and has no
// floor, which is what every derivation assumes beyond a grid's edge.
class FloorBuilder {
 public:
  // Throws InputError for a bad vehicle or config.
  FloorBuilder(const io::VehicleConfig& vehicle, FloorConfig config);

  [[nodiscard]] FloorGrid build(const occupancy::OccupancyMap& map);

  struct Update {
    std::vector<Eigen::Vector2i> status_changed;  // cells, in the grid after any growth
    Eigen::Vector2i shift{0, 0};                  // old cell (ix, iy) is new cell (ix, iy) + shift
    bool grew = false;
    std::size_t tiles_scanned = 0, tiles_classified = 0;  // of 8 x 8 cells
  };
  // Rescans the columns of the changed voxels in a grid this builder built and re-derives
  // the cells they can affect.
  Update update(const occupancy::OccupancyMap& map, std::span<const occupancy::VoxelKey> changed,
                FloorGrid& grid);

 private:
  struct Tiles;  // a set of 8 x 8-cell tiles of a grid
  void grow(const Eigen::Vector2i& lo, const Eigen::Vector2i& hi, FloorGrid& grid, Update& u);
  void rescan(const occupancy::OccupancyMap& map, const Tiles& scanned, Tiles& floors,
              Tiles& headroom, FloorGrid& grid) const;
  void rederive(const Tiles& medians, const Tiles& rows, const Tiles& slopes, const Tiles& classify,
                FloorGrid& grid);

  io::VehicleConfig vehicle_;
  FloorConfig config_;
  int max_gap_ = 0, slope_radius_ = 1, ground_radius_ = 1;  // cells
  int block_z_lo_ = 0, block_z_hi_ = -1;                    // the map's block rows
  // Per cell: the median floor of its 3 x 3 cells, its row minimum over the ground radius,
  // and the ground level (inf where none).
  std::vector<float> median_, rows_, ground_;
};

}  // namespace minemap::feasible
