#include "minemap/feasible/floor_grid.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <map>
#include <optional>
#include <span>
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
  if (!(free_probability > 0.0 && free_probability <= 0.5)) {
    throw InputError("floor: free probability " + std::to_string(free_probability) +
                     " must be in (0, 0.5]");
  }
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

// The 64 columns of one block column (8 x 8 cells) from its blocks at rows bzs, floor heights
// and headroom only (the status is refined with the neighbours).
std::array<FloorCell, 64> scan_block_column(const OccupancyMap& map, int bx, int by,
                                            std::span<const int> bzs, int max_gap,
                                            const FloorConfig& config, double resolution) {
  // Free for the vehicle only when confidently free: a voxel whose evidence is mixed (a thin
  // cable hit in some frames and passed by most rays) counts as unknown.
  const float free_below =
      std::min(map.model().free_below, occupancy::log_odds(config.free_probability));
  const auto classify = [&](float value) {
    const VoxelState s = map.model().classify(value);
    return s == VoxelState::kFree && value >= free_below ? VoxelState::kUnknown : s;
  };
  std::array<FloorCell, 64> cells{};
  if (bzs.empty()) return cells;
  const auto [lo, hi] = std::minmax_element(bzs.begin(), bzs.end());
  const int nz = (*hi - *lo + 1) * occupancy::kBlockEdge;
  std::vector<Column> columns(64);
  for (Column& c : columns) {
    c = {*lo * occupancy::kBlockEdge,
         std::vector<VoxelState>(static_cast<std::size_t>(nz), VoxelState::kUnknown)};
  }
  for (int bz : bzs) {
    const occupancy::BlockData data = *map.find_block_data({bx, by, bz});
    for (int c = 0; c < occupancy::kBlockChildren; ++c) {
      for (int v = 0; v < occupancy::kChildVoxels; ++v) {
        const VoxelKey k = occupancy::voxel_in_child(data.block, c, v);
        const float value = data.dense[c] ? data.dense[c][v] : data.uniform[c];
        columns[static_cast<std::size_t>((k.y & 7) * 8 + (k.x & 7))]
            .states[static_cast<std::size_t>(k.z - columns[0].z0)] = classify(value);
      }
    }
  }
  for (int j = 0; j < 64; ++j) {
    scan_column(columns[static_cast<std::size_t>(j)], resolution, max_gap, config.unknown_is_free,
                cells[static_cast<std::size_t>(j)]);
  }
  return cells;
}

// Slope of the least-squares plane through the floor heights within radius cells that lie
// within one step of the cell's own height (a higher or lower floor is a step, not slope),
// sampled on a sub-grid of about 13 x 13 cells whatever the radius.
float plane_slope_deg(const FloorGrid& grid, int ix, int iy, int radius, double max_step) {
  const float z0 = grid.at(ix, iy).floor_z;
  const int stride = std::max(1, radius / 6);
  const double res = grid.resolution_m;
  // The normal equations' sums for z - z0 = p0 x + p1 y + p2 (x, y in metres from the cell),
  // in the order Eigen's a a^T would add them (the same bits).
  double sxx = 0.0, sxy = 0.0, sx = 0.0, syy = 0.0, sy = 0.0, sxz = 0.0, syz = 0.0, sz = 0.0;
  int n = 0;
  for (int dy = -radius; dy <= radius; dy += stride) {
    const int y = iy + dy;
    if (y < 0 || y >= grid.ny) continue;
    const int room = radius * radius - dy * dy;
    for (int dx = -radius; dx <= radius; dx += stride) {
      const int x = ix + dx;
      if (dx * dx > room || x < 0 || x >= grid.nx) continue;
      const float dz = grid.at(x, y).floor_z - z0;
      if (!(std::abs(dz) <= max_step)) continue;  // also no floor (NaN)
      const double ax = dx * res, ay = dy * res, z = static_cast<double>(dz);
      sxx += ax * ax;
      sxy += ax * ay;
      sx += ax;
      syy += ay * ay;
      sy += ay;
      sxz += ax * z;
      syz += ay * z;
      sz += z;
      ++n;
    }
  }
  if (n < 6) return 0.0f;
  Eigen::Matrix3d ata;
  ata << sxx, sxy, sx, sxy, syy, sy, sx, sy, static_cast<double>(n);
  const Eigen::Vector3d p = ata.ldlt().solve(Eigen::Vector3d(sxz, syz, sz));
  return static_cast<float>(std::atan(std::hypot(p.x(), p.y())) * 180.0 / M_PI);
}

// The local ground level: the lowest (median-filtered) floor within a square of half-size
// radius cells (two separable running minima). Rails and stones rise above it; a ramp's lower
// side sets it, which makes the bump test conservative on slopes. (Not the headroom test: on a
// slope the body stands on the cell's own floor, so the headroom counts from the higher of
// the two.) An isolated low cell (a noisy floor voxel) supports nothing: the median of each
// cell's 3 x 3 floors is the height a wheel meets. Each value is inf where there is none.
float median_floor(const FloorGrid& grid, int ix, int iy) {
  if (!grid.at(ix, iy).has_floor()) return std::numeric_limits<float>::infinity();
  std::array<float, 9> h{};
  std::size_t n = 0;
  for (int d = 0; d < 9; ++d) {
    const int x = ix + d % 3 - 1, y = iy + d / 3 - 1;
    if (grid.contains(x, y) && grid.at(x, y).has_floor()) h[n++] = grid.at(x, y).floor_z;
  }
  std::nth_element(h.begin(), h.begin() + static_cast<std::ptrdiff_t>(n / 2),
                   h.begin() + static_cast<std::ptrdiff_t>(n));
  return h[n / 2];
}

// The minimum of values over cells (ix +- radius, iy) (along x) or (ix, iy +- radius).
float running_min(const FloorGrid& grid, const std::vector<float>& values, int ix, int iy,
                  int radius, bool along_x) {
  float m = std::numeric_limits<float>::infinity();
  if (along_x) {
    const std::size_t row = static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid.nx);
    for (int d = std::max(0, ix - radius); d <= std::min(grid.nx - 1, ix + radius); ++d) {
      m = std::min(m, values[row + static_cast<std::size_t>(d)]);
    }
  } else {
    for (int d = std::max(0, iy - radius); d <= std::min(grid.ny - 1, iy + radius); ++d) {
      m = std::min(m, values[static_cast<std::size_t>(d) * static_cast<std::size_t>(grid.nx) +
                             static_cast<std::size_t>(ix)]);
    }
  }
  return m;
}

// The vehicle's body is a box from ground + ground clearance to ground + height + margin:
// a cell is feasible when its floor stays below the body (no obstacle), the wheels can
// climb to every neighbour (no step), the floor is not too steep and the free space above
// the higher of its floor and the ground reaches the top of the box.
//
// Both cells of a step are marked. Marking only the upper one would do for an exact map (a
// footprint across the step holds it): on the feasibility course it raises the robot's recall
// from 0.816 to 0.853 with no false feasible, but on a map made with SLAM poses, whose walls
// lie a few decimetres off, it let 108 poses in rock through where both sides gave 44
// (docs/feasible.md, "A step's lower cell").
//
// `shape`: step and slope are derived again (a floor within the slope radius moved); without
// it only the status is, from the cell's step and slope as they are.
void classify_cell(const io::VehicleConfig& vehicle, int slope_radius, float ground,
                   FloorGrid& grid, int ix, int iy, bool shape = true) {
  constexpr float kTolerance = 1e-3f;  // float heights of whole voxels
  FloorCell& cell = grid.at(ix, iy);
  if (!cell.has_floor()) return;
  if (shape) {
    float step = 0.0f;
    for (int d = 0; d < 9; ++d) {
      const int nx = ix + d % 3 - 1, ny = iy + d / 3 - 1;
      if (!grid.contains(nx, ny) || !grid.at(nx, ny).has_floor()) continue;
      step = std::max(step, std::abs(cell.floor_z - grid.at(nx, ny).floor_z));
    }
    cell.step_m = step;
    cell.slope_deg = plane_slope_deg(grid, ix, iy, slope_radius, vehicle.max_step_m);
  }
  const float step = cell.step_m;
  const double top = vehicle.height_m + vehicle.margin_m;
  cell.status = CellStatus::kFeasible;
  if (cell.floor_z - ground > vehicle.ground_clearance_m + kTolerance) {
    cell.status = CellStatus::kObstacle;
  } else if (step > vehicle.max_step_m + kTolerance) {
    cell.status = CellStatus::kStep;
  } else if (cell.slope_deg > vehicle.max_slope_deg) {
    cell.status = CellStatus::kSlope;
  } else if (cell.headroom_m - std::max(0.0f, ground - cell.floor_z) + kTolerance < top) {
    cell.status = CellStatus::kHeadroom;
  }
}

std::size_t cell_index(const FloorGrid& grid, int ix, int iy) {
  return static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid.nx) +
         static_cast<std::size_t>(ix);
}

}  // namespace

FloorGrid build_floor_grid(const OccupancyMap& map, const io::VehicleConfig& vehicle,
                           FloorConfig config) {
  return FloorBuilder(vehicle, config).build(map);
}

FloorBuilder::FloorBuilder(const io::VehicleConfig& vehicle, FloorConfig config)
    : vehicle_(vehicle), config_(config) {
  vehicle_.validate();
  config_.validate();
}

FloorGrid FloorBuilder::build(const OccupancyMap& map) {
  FloorGrid grid;
  grid.resolution_m = map.resolution();
  max_gap_ = static_cast<int>(std::floor(vehicle_.ground_clearance_m / grid.resolution_m));
  // The slope the vehicle feels: over half its width at least.
  const double slope_radius = std::max(config_.slope_radius_m, 0.5 * vehicle_.width_m);
  slope_radius_ = std::max(1, static_cast<int>(std::lround(slope_radius / grid.resolution_m)));
  ground_radius_ =
      std::max(1, static_cast<int>(std::ceil(0.5 * vehicle_.width_m / grid.resolution_m)));
  if (map.block_count() == 0) return grid;
  VoxelKey lo = map.block(0).block, hi = lo;
  std::map<std::pair<int, int>, std::vector<int>> block_columns;
  for (std::size_t i = 0; i < map.block_count(); ++i) {
    const VoxelKey b = map.block(i).block;
    lo = {std::min(lo.x, b.x), std::min(lo.y, b.y), std::min(lo.z, b.z)};
    hi = {std::max(hi.x, b.x), std::max(hi.y, b.y), std::max(hi.z, b.z)};
    block_columns[{b.x, b.y}].push_back(b.z);
  }
  block_z_lo_ = lo.z;
  block_z_hi_ = hi.z;
  grid.x0 = lo.x * 8;
  grid.y0 = lo.y * 8;
  grid.nx = (hi.x - lo.x + 1) * 8;
  grid.ny = (hi.y - lo.y + 1) * 8;
  grid.cells.assign(static_cast<std::size_t>(grid.nx) * static_cast<std::size_t>(grid.ny), {});
  const std::vector<std::pair<std::pair<int, int>, std::vector<int>>> list(block_columns.begin(),
                                                                           block_columns.end());
  tbb::parallel_for(std::size_t{0}, list.size(), [&](std::size_t i) {
    const auto [bx, by] = list[i].first;
    const std::array<FloorCell, 64> cells =
        scan_block_column(map, bx, by, list[i].second, max_gap_, config_, grid.resolution_m);
    for (int j = 0; j < 64; ++j) {
      grid.at(bx * 8 + (j & 7) - grid.x0, by * 8 + (j >> 3) - grid.y0) =
          cells[static_cast<std::size_t>(j)];
    }
  });
  const float none = std::numeric_limits<float>::infinity();
  median_.assign(grid.cells.size(), none);
  rows_.assign(grid.cells.size(), none);
  ground_.assign(grid.cells.size(), none);
  const auto each_cell = [&](auto&& f) {
    tbb::parallel_for(0, grid.ny, [&](int iy) {
      for (int ix = 0; ix < grid.nx; ++ix) f(ix, iy);
    });
  };
  each_cell(
      [&](int ix, int iy) { median_[cell_index(grid, ix, iy)] = median_floor(grid, ix, iy); });
  each_cell([&](int ix, int iy) {
    rows_[cell_index(grid, ix, iy)] = running_min(grid, median_, ix, iy, ground_radius_, true);
  });
  each_cell([&](int ix, int iy) {
    ground_[cell_index(grid, ix, iy)] = running_min(grid, rows_, ix, iy, ground_radius_, false);
  });
  each_cell([&](int ix, int iy) {
    classify_cell(vehicle_, slope_radius_, ground_[cell_index(grid, ix, iy)], grid, ix, iy);
  });
  return grid;
}

// A set of 8 x 8 tiles of a grid (tile (tx, ty) holds cells 8 tx .. 8 tx + 7, likewise y).
struct FloorBuilder::Tiles {
  int ntx = 0, nty = 0;
  std::vector<std::uint8_t> in;
  std::vector<int> list;  // tile indices, ty * ntx + tx
  Tiles(int nx, int ny) : ntx(nx / 8), nty(ny / 8), in(static_cast<std::size_t>(ntx * nty), 0) {}
  void add(int t) {
    if (in[static_cast<std::size_t>(t)] != 0) return;
    in[static_cast<std::size_t>(t)] = 1;
    list.push_back(t);
  }
  // The tiles within `cells` cells of this set's tiles.
  [[nodiscard]] Tiles dilated(int cells) const {
    const int r = (cells + 7) / 8;
    Tiles out(ntx * 8, nty * 8);
    for (const int t : list) {
      const int tx = t % ntx, ty = t / ntx;
      for (int y = std::max(0, ty - r); y <= std::min(nty - 1, ty + r); ++y) {
        for (int x = std::max(0, tx - r); x <= std::min(ntx - 1, tx + r); ++x) out.add(y * ntx + x);
      }
    }
    return out;
  }
  void merge(const Tiles& other) {
    for (const int t : other.list) add(t);
  }
  template <class F>
  void for_each_cell(F&& f) const {
    tbb::parallel_for(std::size_t{0}, list.size(), [&](std::size_t i) {
      const int tx = list[i] % ntx, ty = list[i] / ntx;
      for (int j = 0; j < 64; ++j) f(tx * 8 + (j & 7), ty * 8 + (j >> 3));
    });
  }
};

namespace {

bool same_floor(const FloorCell& a, const FloorCell& b) {
  return a.has_floor() == b.has_floor() && (!a.has_floor() || a.floor_z == b.floor_z);
}

}  // namespace

void FloorBuilder::grow(const Eigen::Vector2i& lo, const Eigen::Vector2i& hi, FloorGrid& grid,
                        Update& u) {
  // lo, hi: the cells the grid must hold. Slack of half the grid (at least 64 cells) on each
  // side that grows, so that growing stays rare as a roadway extends.
  int x0 = grid.x0, y0 = grid.y0, x1 = grid.x0 + grid.nx, y1 = grid.y0 + grid.ny;
  const int slack_x = std::max(64, grid.nx / 16 * 8), slack_y = std::max(64, grid.ny / 16 * 8);
  if (lo.x() < x0) x0 = lo.x() - slack_x;
  if (lo.y() < y0) y0 = lo.y() - slack_y;
  if (hi.x() >= x1) x1 = hi.x() + 1 + slack_x;
  if (hi.y() >= y1) y1 = hi.y() + 1 + slack_y;
  if (x0 == grid.x0 && y0 == grid.y0 && x1 == grid.x0 + grid.nx && y1 == grid.y0 + grid.ny) return;
  FloorGrid bigger;
  bigger.resolution_m = grid.resolution_m;
  bigger.x0 = x0;
  bigger.y0 = y0;
  bigger.nx = x1 - x0;
  bigger.ny = y1 - y0;
  bigger.cells.assign(static_cast<std::size_t>(bigger.nx) * static_cast<std::size_t>(bigger.ny),
                      {});
  u.shift = {grid.x0 - x0, grid.y0 - y0};
  const float none = std::numeric_limits<float>::infinity();
  std::vector<float> median(bigger.cells.size(), none), rows(median), ground(median);
  copy_shifted(grid.cells, grid.nx, grid.ny, bigger.cells, bigger.nx, u.shift);
  copy_shifted(median_, grid.nx, grid.ny, median, bigger.nx, u.shift);
  copy_shifted(rows_, grid.nx, grid.ny, rows, bigger.nx, u.shift);
  copy_shifted(ground_, grid.nx, grid.ny, ground, bigger.nx, u.shift);
  grid = std::move(bigger);
  median_ = std::move(median);
  rows_ = std::move(rows);
  ground_ = std::move(ground);
  u.grew = true;
}

FloorBuilder::Update FloorBuilder::update(const OccupancyMap& map,
                                          std::span<const VoxelKey> changed, FloorGrid& grid) {
  Update u;
  if (changed.empty()) return u;
  if (grid.nx == 0) {  // nothing built yet: a first build
    grid = build(map);
    u.grew = true;
    for (int iy = 0; iy < grid.ny; ++iy) {
      for (int ix = 0; ix < grid.nx; ++ix) u.status_changed.emplace_back(ix, iy);
    }
    return u;
  }
  Eigen::Vector2i lo(changed[0].x, changed[0].y), hi = lo;
  for (const VoxelKey& k : changed) {
    lo = lo.cwiseMin(Eigen::Vector2i(k.x >> 3 << 3, k.y >> 3 << 3));
    hi = hi.cwiseMax(Eigen::Vector2i((k.x >> 3 << 3) + 7, (k.y >> 3 << 3) + 7));
    block_z_lo_ = std::min(block_z_lo_, k.z >> 3);
    block_z_hi_ = std::max(block_z_hi_, k.z >> 3);
  }
  grow(lo, hi, grid, u);
  Tiles scanned(grid.nx, grid.ny);
  for (const VoxelKey& k : changed) {
    scanned.add(((k.y - grid.y0) >> 3) * (grid.nx / 8) + ((k.x - grid.x0) >> 3));
  }
  u.tiles_scanned = scanned.list.size();
  // Statuses before, per tile touched, to tell which cells changed.
  std::map<int, std::array<CellStatus, 64>> before;
  const auto remember = [&](const Tiles& tiles) {
    for (const int t : tiles.list) {
      if (before.count(t) != 0) continue;
      std::array<CellStatus, 64>& s = before[t];
      for (int j = 0; j < 64; ++j) {
        s[static_cast<std::size_t>(j)] =
            grid.at((t % scanned.ntx) * 8 + (j & 7), (t / scanned.ntx) * 8 + (j >> 3)).status;
      }
    }
  };
  remember(scanned);
  Tiles floors(grid.nx, grid.ny), classify(grid.nx, grid.ny);
  rescan(map, scanned, floors, classify, grid);
  // A median moves within a cell of a moved floor; a row minimum within the ground radius
  // along x of a moved median, and the ground within the radius along y of that: within the
  // square of the radius around the medians, which the row tiles (dilated in both axes) cover.
  const Tiles medians = floors.dilated(1);
  const Tiles rows = medians.dilated(ground_radius_);
  // Step and slope move only within the slope radius (at least a cell) of a moved floor; the
  // status also where the ground or the headroom moved.
  const Tiles slopes = floors.dilated(std::max(1, slope_radius_));
  classify.merge(rows);
  classify.merge(slopes);
  remember(classify);
  u.tiles_classified = classify.list.size();
  rederive(medians, rows, slopes, classify, grid);
  for (const auto& [t, statuses] : before) {
    for (int j = 0; j < 64; ++j) {
      const int ix = (t % scanned.ntx) * 8 + (j & 7), iy = (t / scanned.ntx) * 8 + (j >> 3);
      if (grid.at(ix, iy).status != statuses[static_cast<std::size_t>(j)]) {
        u.status_changed.emplace_back(ix, iy);
      }
    }
  }
  return u;
}

// Rescans the columns of the scanned tiles; a tile whose floor heights changed goes to floors
// (it moves its neighbours' ground, step and slope), one whose headroom alone changed to
// headroom (only its own cells).
void FloorBuilder::rescan(const OccupancyMap& map, const Tiles& scanned, Tiles& floors,
                          Tiles& headroom, FloorGrid& grid) const {
  std::vector<std::uint8_t> floor_moved(scanned.list.size(), 0), headroom_moved(floor_moved);
  tbb::parallel_for(std::size_t{0}, scanned.list.size(), [&](std::size_t i) {
    const int tx = scanned.list[i] % scanned.ntx, ty = scanned.list[i] / scanned.ntx;
    const int bx = (grid.x0 >> 3) + tx, by = (grid.y0 >> 3) + ty;
    std::vector<int> bzs;
    for (int bz = block_z_lo_; bz <= block_z_hi_; ++bz) {
      if (map.find_block_data({bx, by, bz})) bzs.push_back(bz);
    }
    const std::array<FloorCell, 64> cells =
        scan_block_column(map, bx, by, bzs, max_gap_, config_, grid.resolution_m);
    for (int j = 0; j < 64; ++j) {
      FloorCell& cell = grid.at(tx * 8 + (j & 7), ty * 8 + (j >> 3));
      const FloorCell& now = cells[static_cast<std::size_t>(j)];
      if (!same_floor(cell, now)) {
        floor_moved[i] = 1;
      } else if (now.has_floor() && cell.headroom_m != now.headroom_m) {
        headroom_moved[i] = 1;
      }
      if (!now.has_floor()) {
        cell = now;  // rock or unknown: final
      } else {
        cell.floor_z = now.floor_z;
        cell.headroom_m = now.headroom_m;
      }
    }
  });
  for (std::size_t i = 0; i < scanned.list.size(); ++i) {
    if (floor_moved[i] != 0) floors.add(scanned.list[i]);
    if (headroom_moved[i] != 0) headroom.add(scanned.list[i]);
  }
}

// The medians, then the row minima and the ground (both over the row tiles), then step, slope
// and status.
void FloorBuilder::rederive(const Tiles& medians, const Tiles& rows, const Tiles& slopes,
                            const Tiles& classify, FloorGrid& grid) {
  medians.for_each_cell(
      [&](int ix, int iy) { median_[cell_index(grid, ix, iy)] = median_floor(grid, ix, iy); });
  rows.for_each_cell([&](int ix, int iy) {
    rows_[cell_index(grid, ix, iy)] = running_min(grid, median_, ix, iy, ground_radius_, true);
  });
  rows.for_each_cell([&](int ix, int iy) {
    ground_[cell_index(grid, ix, iy)] = running_min(grid, rows_, ix, iy, ground_radius_, false);
  });
  classify.for_each_cell([&](int ix, int iy) {
    FloorCell& cell = grid.at(ix, iy);
    if (!cell.has_floor()) {
      cell.step_m = 0.0f;
      cell.slope_deg = 0.0f;
      return;
    }
    const bool shape = slopes.in[static_cast<std::size_t>((iy / 8) * slopes.ntx + ix / 8)] != 0;
    classify_cell(vehicle_, slope_radius_, ground_[cell_index(grid, ix, iy)], grid, ix, iy, shape);
  });
}

}  // namespace minemap::feasible
