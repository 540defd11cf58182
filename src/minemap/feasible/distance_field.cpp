#include "minemap/feasible/distance_field.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/feasible/edt.hpp"

namespace minemap::feasible {

using occupancy::BlockData;
using occupancy::kBlockEdge;
using occupancy::OccupancyMap;
using occupancy::VoxelState;

namespace {

constexpr int kTileEdge = 128;  // voxels along x and y of a full-build tile (a multiple of 8)

std::uint64_t pack(const VoxelKey& b) {
  constexpr std::int64_t kOffset = std::int64_t{1} << 20;
  return (static_cast<std::uint64_t>(b.x + kOffset) << 42) |
         (static_cast<std::uint64_t>(b.y + kOffset) << 21) |
         static_cast<std::uint64_t>(b.z + kOffset);
}

int floor_div(int v, int d) { return v >= 0 ? v / d : -((-v + d - 1) / d); }

// One separable pass over a dense grid, x fastest, along the given axis. Lines along y and
// z are visited with x innermost, so neighbouring lines share cache lines.
void squared_distance_pass(std::vector<std::int32_t>& g, int nx, int ny, int nz, int axis,
                           std::int32_t cap) {
  const std::ptrdiff_t sy = nx, sz = static_cast<std::ptrdiff_t>(nx) * ny;
  if (axis == 0) {
    tbb::parallel_for(tbb::blocked_range<int>(0, ny * nz), [&](const tbb::blocked_range<int>& r) {
      EnvelopeScratch s;
      for (int line = r.begin(); line < r.end(); ++line) {
        squared_distance_1d(g.data() + static_cast<std::ptrdiff_t>(line) * nx, nx, 1, cap, s);
      }
    });
    return;
  }
  // Along y: one task per z slice, lines of ny at stride nx; along z: per y row, nz at nx * ny.
  const int outer = axis == 1 ? nz : ny;
  const std::ptrdiff_t outer_stride = axis == 1 ? sz : sy, stride = axis == 1 ? sy : sz;
  const auto n = static_cast<std::size_t>(axis == 1 ? ny : nz);
  tbb::parallel_for(tbb::blocked_range<int>(0, outer), [&](const tbb::blocked_range<int>& r) {
    EnvelopeScratch s;
    for (int o = r.begin(); o < r.end(); ++o) {
      for (int x = 0; x < nx; ++x)
        squared_distance_1d(g.data() + o * outer_stride + x, n, stride, cap, s);
    }
  });
}

}  // namespace

void DistanceFieldConfig::validate(double resolution_m) const {
  const double cells = max_distance_m / resolution_m;
  if (!std::isfinite(max_distance_m) || max_distance_m <= 0.0 || cells > 255.0) {
    throw InputError("distance field: max distance " + std::to_string(max_distance_m) +
                     " m must be > 0 and at most 255 voxels (" +
                     std::to_string(255.0 * resolution_m) + " m at this resolution)");
  }
}

DistanceField::DistanceField(double resolution_m, DistanceFieldConfig config)
    : config_(config), resolution_(resolution_m) {
  config_.validate(resolution_m);
  cap_cells_ = static_cast<std::int32_t>(std::floor(config_.max_distance_m / resolution_m));
}

DistanceField::DistanceField(const OccupancyMap& map, DistanceFieldConfig config)
    : DistanceField(map.resolution(), config) {
  keeps_passes_ = config_.unknown_is_obstacle;
  for (std::size_t i = 0; i < map.block_count(); ++i) {
    const BlockData b = map.block(i);
    if (!stores(map, b)) continue;
    allocate(b.block);
  }
  if (!domain_) return;
  compute_tiled(map, *domain_, true);
}

bool DistanceField::is_site(const occupancy::LogOddsModel& model, float log_odds) const {
  const VoxelState s = model.classify(log_odds);
  return config_.unknown_is_obstacle ? s != VoxelState::kFree : s == VoxelState::kOccupied;
}

bool DistanceField::stores(const OccupancyMap& map, const BlockData& b) const {
  if (!config_.unknown_is_obstacle) return true;
  const occupancy::LogOddsModel& model = map.model();
  for (int c = 0; c < occupancy::kBlockChildren; ++c) {
    if (b.dense[c] == nullptr) {
      if (model.classify(b.uniform[c]) == VoxelState::kFree) return true;
      continue;
    }
    for (int v = 0; v < occupancy::kChildVoxels; ++v) {
      if (model.classify(b.dense[c][v]) == VoxelState::kFree) return true;
    }
  }
  return false;
}

std::int32_t DistanceField::find(const VoxelKey& block) const {
  const auto it = index_.find(pack(block));
  return it == index_.end() ? -1 : it->second;
}

std::int32_t DistanceField::allocate(const VoxelKey& block) {
  const auto [it, inserted] =
      index_.try_emplace(pack(block), static_cast<std::int32_t>(coords_.size()));
  if (inserted) {
    coords_.push_back(block);
    values_.emplace_back();
    values_.back().fill(kObstacle);
    if (keeps_passes_) {
      passes_.emplace_back();
      passes_.back().x.fill(kObstacle);
      passes_.back().xy.fill(kObstacle);
    }
    const VoxelKey lo{block.x * kBlockEdge, block.y * kBlockEdge, block.z * kBlockEdge};
    const VoxelKey hi{lo.x + kBlockEdge - 1, lo.y + kBlockEdge - 1, lo.z + kBlockEdge - 1};
    if (!domain_) {
      domain_ = Box{lo, hi};
    } else {
      for (int a = 0; a < 3; ++a) {
        domain_->lo[a] = std::min(domain_->lo[a], lo[a]);
        domain_->hi[a] = std::max(domain_->hi[a], hi[a]);
      }
    }
  }
  return it->second;
}

void DistanceField::set_block(const VoxelKey& block_coords,
                              std::span<const std::uint16_t, 512> values) {
  const std::int32_t b = allocate(block_coords);
  std::copy(values.begin(), values.end(), values_[static_cast<std::size_t>(b)].begin());
}

// Exact distances for the voxels of out: the window reaches cap voxels beyond out, clipped
// to one voxel beyond the domain (every voxel outside the domain is an obstacle, or no
// obstacle at all when unknown is not one, so the shell shields what lies further).
void DistanceField::compute(const OccupancyMap& map, const Box& out) {
  Box g;
  for (int a = 0; a < 3; ++a) {
    g.lo[a] = std::min(out.lo[a], std::max(out.lo[a] - cap_cells_, domain_->lo[a] - 1));
    g.hi[a] = std::max(out.hi[a], std::min(out.hi[a] + cap_cells_, domain_->hi[a] + 1));
  }
  const int nx = g.hi.x - g.lo.x + 1, ny = g.hi.y - g.lo.y + 1, nz = g.hi.z - g.lo.z + 1;
  const std::int32_t outside = config_.unknown_is_obstacle ? 0 : kFar;
  std::vector<std::int32_t> grid(static_cast<std::size_t>(nx) * ny * nz, outside);
  const auto at = [&](int x, int y, int z) {
    return (static_cast<std::size_t>(z - g.lo.z) * ny + static_cast<std::size_t>(y - g.lo.y)) * nx +
           static_cast<std::size_t>(x - g.lo.x);
  };
  const occupancy::LogOddsModel& model = map.model();
  const VoxelKey blo{floor_div(g.lo.x, 8), floor_div(g.lo.y, 8), floor_div(g.lo.z, 8)};
  const VoxelKey bhi{floor_div(g.hi.x, 8), floor_div(g.hi.y, 8), floor_div(g.hi.z, 8)};
  // Gather and write-back run over rows of blocks in parallel: each row owns its voxels.
  tbb::parallel_for(blo.y, bhi.y + 1, [&](int by) {
    for (int bz = blo.z; bz <= bhi.z; ++bz) {
      for (int bx = blo.x; bx <= bhi.x; ++bx) {
        const std::optional<BlockData> data = map.find_block_data({bx, by, bz});
        if (!data) continue;
        for (int c = 0; c < occupancy::kBlockChildren; ++c) {
          for (int v = 0; v < occupancy::kChildVoxels; ++v) {
            const VoxelKey k = occupancy::voxel_in_child(data->block, c, v);
            if (k.x < g.lo.x || k.x > g.hi.x || k.y < g.lo.y || k.y > g.hi.y || k.z < g.lo.z ||
                k.z > g.hi.z) {
              continue;
            }
            const float value = data->dense[c] ? data->dense[c][v] : data->uniform[c];
            grid[at(k.x, k.y, k.z)] = is_site(model, value) ? 0 : kFar;
          }
        }
      }
    }
  });
  // The field's blocks in out, looked up once for the three write-backs.
  std::vector<std::pair<VoxelKey, std::int32_t>> blocks;
  for (int by = floor_div(out.lo.y, 8); by <= floor_div(out.hi.y, 8); ++by) {
    for (int bz = floor_div(out.lo.z, 8); bz <= floor_div(out.hi.z, 8); ++bz) {
      for (int bx = floor_div(out.lo.x, 8); bx <= floor_div(out.hi.x, 8); ++bx) {
        const std::int32_t b = find({bx, by, bz});
        if (b >= 0) blocks.emplace_back(VoxelKey{bx, by, bz}, b);
      }
    }
  }
  // Pass results go back into the blocks of out, blocks in parallel (each owns its voxels).
  const auto write_back = [&](auto&& target) {
    tbb::parallel_for(std::size_t{0}, blocks.size(), [&](std::size_t i) {
      const auto& [key, b] = blocks[i];
      BlockValues& values = target(b);
      // Rows of 8 along x, clipped to out.
      const int x0 = std::max(key.x * 8, out.lo.x), x1 = std::min(key.x * 8 + 7, out.hi.x);
      for (int z = std::max(key.z * 8, out.lo.z); z <= std::min(key.z * 8 + 7, out.hi.z); ++z) {
        for (int y = std::max(key.y * 8, out.lo.y); y <= std::min(key.y * 8 + 7, out.hi.y); ++y) {
          const std::int32_t* row = grid.data() + at(x0, y, z);
          std::uint16_t* dst = values.data() + ((z & 7) << 6) + ((y & 7) << 3);
          for (int x = x0; x <= x1; ++x, ++row) {
            dst[x & 7] = *row >= kFar ? kBeyond : static_cast<std::uint16_t>(*row);
          }
        }
      }
    });
  };
  const std::int32_t cap = cap_cells_ * cap_cells_;
  squared_distance_pass(grid, nx, ny, nz, 0, cap);
  if (keeps_passes_) write_back([&](std::int32_t b) -> BlockValues& { return passes_[b].x; });
  squared_distance_pass(grid, nx, ny, nz, 1, cap);
  if (keeps_passes_) write_back([&](std::int32_t b) -> BlockValues& { return passes_[b].xy; });
  squared_distance_pass(grid, nx, ny, nz, 2, cap);
  write_back([&](std::int32_t b) -> BlockValues& { return values_[b]; });
}

// Splits out into tiles of kTileEdge^2 columns aligned to the tile grid and computes the
// tiles that hold stored blocks (each block lies in one tile, so tiles run in parallel).
void DistanceField::compute_tiled(const OccupancyMap& map, const Box& out, bool parallel_tiles) {
  std::set<std::pair<int, int>> tiles;
  for (const VoxelKey& b : coords_) {
    const int tx = floor_div(b.x * 8, kTileEdge), ty = floor_div(b.y * 8, kTileEdge);
    if (b.z * 8 + 7 < out.lo.z || b.z * 8 > out.hi.z) continue;
    if ((tx + 1) * kTileEdge - 1 < out.lo.x || tx * kTileEdge > out.hi.x) continue;
    if ((ty + 1) * kTileEdge - 1 < out.lo.y || ty * kTileEdge > out.hi.y) continue;
    tiles.insert({tx, ty});
  }
  const std::vector<std::pair<int, int>> list(tiles.begin(), tiles.end());
  const auto run = [&](std::size_t i) {
    Box tile = out;
    tile.lo.x = std::max(out.lo.x, list[i].first * kTileEdge);
    tile.hi.x = std::min(out.hi.x, (list[i].first + 1) * kTileEdge - 1);
    tile.lo.y = std::max(out.lo.y, list[i].second * kTileEdge);
    tile.hi.y = std::min(out.hi.y, (list[i].second + 1) * kTileEdge - 1);
    compute(map, tile);
  };
  if (parallel_tiles) {
    tbb::parallel_for(std::size_t{0}, list.size(), run);
  } else {
    for (std::size_t i = 0; i < list.size(); ++i) run(i);
  }
}

DistanceFieldUpdate DistanceField::update(const OccupancyMap& map,
                                          std::span<const VoxelKey> changed) {
  DistanceFieldUpdate stats;
  stats.changed_voxels = changed.size();
  // Only a change of obstacle status moves distances (unknown -> occupied does not when
  // unknown is an obstacle); the field's own values tell the old status.
  std::vector<SiteChange> moved;
  const occupancy::LogOddsModel& model = map.model();
  for (const VoxelKey& k : changed) {
    const bool site_now = is_site(model, map.log_odds(k));
    const std::optional<std::uint16_t> old = squared_cells(k);
    const bool site_before = old && *old == kObstacle;
    if (site_now == site_before && old) continue;
    moved.push_back({k, site_now});
    const VoxelKey b = occupancy::block_of(k);
    if (find(b) >= 0) continue;
    const std::optional<BlockData> data = map.find_block_data(b);
    if (data && stores(map, *data)) {
      allocate(b);
      ++stats.new_blocks;
    }
  }
  if (!domain_ || moved.empty()) return stats;
  if (keeps_passes_ && update_lines(moved, stats)) return stats;
  stats.moved_voxels = moved.size();
  Box out{moved.front().key, moved.front().key};
  for (const SiteChange& m : moved) {
    for (int a = 0; a < 3; ++a) {
      out.lo[a] = std::min(out.lo[a], m.key[a] - cap_cells_);
      out.hi[a] = std::max(out.hi[a], m.key[a] + cap_cells_);
    }
  }
  stats.window_voxels = static_cast<std::size_t>(out.hi.x - out.lo.x + 1) *
                        static_cast<std::size_t>(out.hi.y - out.lo.y + 1) *
                        static_cast<std::size_t>(out.hi.z - out.lo.z + 1);
  compute_tiled(map, out, false);
  return stats;
}

std::optional<std::uint16_t> DistanceField::squared_cells(const VoxelKey& key) const {
  const std::int32_t b = find(occupancy::block_of(key));
  if (b < 0) {
    if (config_.unknown_is_obstacle) return kObstacle;
    return std::nullopt;
  }
  const int i = (key.x & 7) | ((key.y & 7) << 3) | ((key.z & 7) << 6);
  return values_[static_cast<std::size_t>(b)][static_cast<std::size_t>(i)];
}

std::optional<double> DistanceField::voxel_distance(const VoxelKey& key) const {
  const std::optional<std::uint16_t> sq = squared_cells(key);
  if (!sq) return std::nullopt;
  if (*sq == kBeyond) return config_.max_distance_m;
  return std::min(config_.max_distance_m, std::sqrt(static_cast<double>(*sq)) * resolution_);
}

double DistanceField::distance(const Eigen::Vector3d& point) const {
  const Eigen::Vector3d u = point / resolution_ - Eigen::Vector3d::Constant(0.5);
  const Eigen::Vector3d base = u.array().floor();
  const Eigen::Vector3d t = u - base;
  double sum = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
    const VoxelKey k{static_cast<int>(base.x()) + dx, static_cast<int>(base.y()) + dy,
                     static_cast<int>(base.z()) + dz};
    const double w =
        (dx ? t.x() : 1.0 - t.x()) * (dy ? t.y() : 1.0 - t.y()) * (dz ? t.z() : 1.0 - t.z());
    sum += w * voxel_distance(k).value_or(0.0);
  }
  return sum;
}

Eigen::Vector3d DistanceField::gradient(const Eigen::Vector3d& point) const {
  const VoxelKey k = key(point);
  Eigen::Vector3d g;
  for (int a = 0; a < 3; ++a) {
    VoxelKey lo = k, hi = k;
    --lo[a];
    ++hi[a];
    g[a] =
        (voxel_distance(hi).value_or(0.0) - voxel_distance(lo).value_or(0.0)) / (2.0 * resolution_);
  }
  return g;
}

std::size_t DistanceField::memory_bytes() const {
  return sizeof(*this) + values_.capacity() * sizeof(BlockValues) +
         passes_.capacity() * sizeof(BlockPasses) + coords_.capacity() * sizeof(VoxelKey) +
         index_.size() * (sizeof(std::uint64_t) + sizeof(std::int32_t) + 2 * sizeof(void*)) +
         index_.bucket_count() * sizeof(void*);
}

}  // namespace minemap::feasible
