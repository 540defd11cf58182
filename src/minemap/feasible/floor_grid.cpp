#include "minemap/feasible/floor_grid.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <map>
#include <optional>
#include <string>

#include "minemap/core/error.hpp"

namespace minemap::feasible {

using occupancy::OccupancyMap;
using occupancy::VoxelKey;
using occupancy::VoxelState;

const char* to_string(CellStatus status) {
  switch (status) {
    case CellStatus::kFeasible:
      return "feasible";
    case CellStatus::kRock:
      return "rock";
    case CellStatus::kUnknown:
      return "unknown";
    case CellStatus::kObstacle:
      return "obstacle";
    case CellStatus::kStep:
      return "step";
    case CellStatus::kSlope:
      return "slope";
    case CellStatus::kHeadroom:
      return "headroom";
  }
  return "?";
}

void FloorConfig::validate() const {
  if (!std::isfinite(slope_radius_m) || slope_radius_m <= 0.0 || slope_radius_m > 5.0) {
    throw InputError("floor: slope radius " + std::to_string(slope_radius_m) +
                     " m must be in (0, 5]");
  }
}

std::array<std::size_t, kCellStatusCount> FloorGrid::counts() const {
  std::array<std::size_t, kCellStatusCount> n{};
  for (const FloorCell& c : cells) ++n[static_cast<std::size_t>(c.status)];
  return n;
}

namespace {

// One column's voxel states from its lowest stored block upwards.
struct Column {
  int z0 = 0;
  std::vector<VoxelState> states;
};

// The floor of a column: the lowest occupied voxel with free space above it (a gap of
// unknown voxels no higher than the vehicle's ground clearance allowed) whose free run is
// taller than that gap; the headroom runs from the floor's top to the first voxel above
// that is not free.
void scan_column(const Column& col, double resolution, int max_gap, bool unknown_is_free,
                 FloorCell& cell) {
  const int n = static_cast<int>(col.states.size());
  bool any_free = false, any_occupied = false;
  for (VoxelState s : col.states) {
    any_free |= s == VoxelState::kFree;
    any_occupied |= s == VoxelState::kOccupied;
  }
  if (!any_free) {
    cell.status = any_occupied ? CellStatus::kRock : CellStatus::kUnknown;
    return;
  }
  const auto passable = [&](VoxelState s) {
    return s == VoxelState::kFree || (unknown_is_free && s == VoxelState::kUnknown);
  };
  // A candidate whose free run is shorter than the gap lies inside the floor's clutter (a
  // voxel of air between the floor and a rail's top): the surface above it is the floor.
  std::optional<std::pair<int, int>> first;  // floor voxel, first non-free voxel above
  for (int z = 0; z + 1 < n; ++z) {
    if (col.states[static_cast<std::size_t>(z)] != VoxelState::kOccupied) continue;
    int above = z + 1;
    while (above < n && above - z - 1 < max_gap &&
           col.states[static_cast<std::size_t>(above)] == VoxelState::kUnknown) {
      ++above;
    }
    if (above >= n || col.states[static_cast<std::size_t>(above)] != VoxelState::kFree) continue;
    int top = above;
    while (top < n && passable(col.states[static_cast<std::size_t>(top)])) ++top;
    if (!first) first = {z, top};
    if (top - z - 1 > max_gap) {
      first = {z, top};
      break;
    }
  }
  if (!first) {
    cell.status = CellStatus::kUnknown;
    return;
  }
  cell.floor_z = static_cast<float>((col.z0 + first->first + 1) * resolution);
  cell.headroom_m = static_cast<float>((first->second - first->first - 1) * resolution);
  cell.status = CellStatus::kFeasible;  // refined with the neighbours
}

// Fills floor heights and headroom column by column, one block column (8 x 8) per task.
void scan_columns(const OccupancyMap& map, int max_gap, bool unknown_is_free, FloorGrid& grid) {
  std::map<std::pair<int, int>, std::vector<int>> block_columns;
  for (std::size_t i = 0; i < map.block_count(); ++i) {
    const VoxelKey b = map.block(i).block;
    block_columns[{b.x, b.y}].push_back(b.z);
  }
  std::vector<std::pair<std::pair<int, int>, std::vector<int>>> list(block_columns.begin(),
                                                                      block_columns.end());
  tbb::parallel_for(std::size_t{0}, list.size(), [&](std::size_t i) {
    const auto [bx, by] = list[i].first;
    const auto [lo, hi] = std::minmax_element(list[i].second.begin(), list[i].second.end());
    const int nz = (*hi - *lo + 1) * occupancy::kBlockEdge;
    std::vector<Column> columns(64);
    for (Column& c : columns) c = {*lo * occupancy::kBlockEdge, std::vector<VoxelState>(static_cast<std::size_t>(nz), VoxelState::kUnknown)};
    for (int bz : list[i].second) {
      const occupancy::BlockData data = *map.find_block_data({bx, by, bz});
      for (int c = 0; c < occupancy::kBlockChildren; ++c) {
        for (int v = 0; v < occupancy::kChildVoxels; ++v) {
          const VoxelKey k = occupancy::voxel_in_child(data.block, c, v);
          const float value = data.dense[c] ? data.dense[c][v] : data.uniform[c];
          columns[static_cast<std::size_t>((k.y & 7) * 8 + (k.x & 7))]
              .states[static_cast<std::size_t>(k.z - columns[0].z0)] = map.model().classify(value);
        }
      }
    }
    for (int j = 0; j < 64; ++j) {
      const int ix = bx * 8 + (j & 7) - grid.x0, iy = by * 8 + (j >> 3) - grid.y0;
      scan_column(columns[static_cast<std::size_t>(j)], grid.resolution_m, max_gap,
                  unknown_is_free, grid.at(ix, iy));
    }
  });
}

// Slope of the least-squares plane through the floor heights within radius cells that lie
// within one step of the cell's own height (a higher or lower floor is a step, not slope),
// sampled on a sub-grid of about 13 x 13 cells whatever the radius.
float plane_slope_deg(const FloorGrid& grid, int ix, int iy, int radius, double max_step) {
  const float z0 = grid.at(ix, iy).floor_z;
  const int stride = std::max(1, radius / 6);
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  int n = 0;
  for (int dy = -radius; dy <= radius; dy += stride) {
    for (int dx = -radius; dx <= radius; dx += stride) {
      if (dx * dx + dy * dy > radius * radius || !grid.contains(ix + dx, iy + dy)) continue;
      const FloorCell& c = grid.at(ix + dx, iy + dy);
      if (!c.has_floor() || std::abs(c.floor_z - z0) > max_step) continue;
      const Eigen::Vector3d a(dx * grid.resolution_m, dy * grid.resolution_m, 1.0);
      ata += a * a.transpose();
      atb += a * static_cast<double>(c.floor_z - z0);
      ++n;
    }
  }
  if (n < 6) return 0.0f;
  const Eigen::Vector3d p = ata.ldlt().solve(atb);
  return static_cast<float>(std::atan(std::hypot(p.x(), p.y())) * 180.0 / M_PI);
}

// The local ground level: the lowest (median-filtered) floor within a square of half-size radius cells
// (two separable running minima). Rails and stones rise above it; a ramp's lower side
// sets it, which makes the headroom and bump tests conservative on slopes.
std::vector<float> ground_level(const FloorGrid& grid, int radius) {
  const float none = std::numeric_limits<float>::infinity();
  std::vector<float> rows(grid.cells.size(), none), out(grid.cells.size(), none);
  const auto idx = [&](int ix, int iy) {
    return static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid.nx) + static_cast<std::size_t>(ix);
  };
  // An isolated low cell (a noisy floor voxel) supports nothing: the median of each
  // cell's 3 x 3 floors is the height a wheel meets.
  std::vector<float> median(grid.cells.size(), none);
  tbb::parallel_for(0, grid.ny, [&](int iy) {
    std::array<float, 9> h{};
    for (int ix = 0; ix < grid.nx; ++ix) {
      if (!grid.at(ix, iy).has_floor()) continue;
      std::size_t n = 0;
      for (int d = 0; d < 9; ++d) {
        const int x = ix + d % 3 - 1, y = iy + d / 3 - 1;
        if (grid.contains(x, y) && grid.at(x, y).has_floor()) h[n++] = grid.at(x, y).floor_z;
      }
      std::nth_element(h.begin(), h.begin() + static_cast<std::ptrdiff_t>(n / 2), h.begin() + static_cast<std::ptrdiff_t>(n));
      median[idx(ix, iy)] = h[n / 2];
    }
  });
  tbb::parallel_for(0, grid.ny, [&](int iy) {
    for (int ix = 0; ix < grid.nx; ++ix) {
      float m = none;
      for (int d = std::max(0, ix - radius); d <= std::min(grid.nx - 1, ix + radius); ++d) {
        m = std::min(m, median[idx(d, iy)]);
      }
      rows[idx(ix, iy)] = m;
    }
  });
  tbb::parallel_for(0, grid.ny, [&](int iy) {
    for (int ix = 0; ix < grid.nx; ++ix) {
      float m = none;
      for (int d = std::max(0, iy - radius); d <= std::min(grid.ny - 1, iy + radius); ++d) {
        m = std::min(m, rows[idx(ix, d)]);
      }
      out[idx(ix, iy)] = m;
    }
  });
  return out;
}

// The vehicle's body is a box from ground + ground clearance to ground + height + margin:
// a cell is feasible when its floor stays below the body (no obstacle), the wheels can
// climb to every neighbour (no step), the floor is not too steep and the free space
// above it reaches the top of the box.
void classify_cells(const io::VehicleConfig& vehicle, const FloorConfig& config,
                    FloorGrid& grid) {
  constexpr float kTolerance = 1e-3f;  // float heights of whole voxels
  // The slope the vehicle feels: over half its width at least.
  const double slope_radius = std::max(config.slope_radius_m, 0.5 * vehicle.width_m);
  const int radius = std::max(1, static_cast<int>(std::lround(slope_radius / grid.resolution_m)));
  const int ground_radius =
      std::max(1, static_cast<int>(std::ceil(0.5 * vehicle.width_m / grid.resolution_m)));
  const std::vector<float> ground = ground_level(grid, ground_radius);
  const double top = vehicle.height_m + vehicle.margin_m;
  tbb::parallel_for(0, grid.ny, [&](int iy) {
    for (int ix = 0; ix < grid.nx; ++ix) {
      FloorCell& cell = grid.at(ix, iy);
      if (!cell.has_floor()) continue;
      float step = 0.0f;
      for (int d = 0; d < 9; ++d) {
        const int nx = ix + d % 3 - 1, ny = iy + d / 3 - 1;
        if (!grid.contains(nx, ny) || !grid.at(nx, ny).has_floor()) continue;
        step = std::max(step, std::abs(cell.floor_z - grid.at(nx, ny).floor_z));
      }
      cell.step_m = step;
      cell.slope_deg = plane_slope_deg(grid, ix, iy, radius, vehicle.max_step_m);
      const float g = ground[static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid.nx) + static_cast<std::size_t>(ix)];
      if (cell.floor_z - g > vehicle.ground_clearance_m + kTolerance) {
        cell.status = CellStatus::kObstacle;
      } else if (step > vehicle.max_step_m + kTolerance) {
        cell.status = CellStatus::kStep;
      } else if (cell.slope_deg > vehicle.max_slope_deg) {
        cell.status = CellStatus::kSlope;
      } else if (cell.floor_z + cell.headroom_m - g + kTolerance < top) {
        cell.status = CellStatus::kHeadroom;
      }
    }
  });
}

}  // namespace

FloorGrid build_floor_grid(const OccupancyMap& map, const io::VehicleConfig& vehicle,
                           FloorConfig config) {
  vehicle.validate();
  config.validate();
  FloorGrid grid;
  grid.resolution_m = map.resolution();
  if (map.block_count() == 0) return grid;
  VoxelKey lo = map.block(0).block, hi = lo;
  for (std::size_t i = 0; i < map.block_count(); ++i) {
    const VoxelKey b = map.block(i).block;
    lo = {std::min(lo.x, b.x), std::min(lo.y, b.y), 0};
    hi = {std::max(hi.x, b.x), std::max(hi.y, b.y), 0};
  }
  grid.x0 = lo.x * 8;
  grid.y0 = lo.y * 8;
  grid.nx = (hi.x - lo.x + 1) * 8;
  grid.ny = (hi.y - lo.y + 1) * 8;
  grid.cells.assign(static_cast<std::size_t>(grid.nx) * static_cast<std::size_t>(grid.ny), {});
  const int max_gap = static_cast<int>(std::floor(vehicle.ground_clearance_m / grid.resolution_m));
  scan_columns(map, max_gap, config.unknown_is_free, grid);
  classify_cells(vehicle, config, grid);
  return grid;
}

}  // namespace minemap::feasible
