// Queries on the octree view: coarser levels, boxes, leaves and ray casts.

#include <algorithm>
#include <cmath>

#include "minemap/core/error.hpp"
#include "minemap/occupancy/occupancy_map.hpp"
#include "minemap/occupancy/ray_traversal.hpp"

namespace minemap::occupancy {

namespace {

float max_known(float a, float b) {
  if (!is_known(a)) return b;
  if (!is_known(b)) return a;
  return std::max(a, b);
}

// Inclusive key range of the voxels whose centres lie in [lo, hi]; empty if lo > hi.
std::pair<VoxelKey, VoxelKey> center_range(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                           double inverse_resolution) {
  VoxelKey a, b;
  for (int i = 0; i < 3; ++i) {
    a[i] = static_cast<std::int32_t>(std::ceil(lo[i] * inverse_resolution - 0.5));
    b[i] = static_cast<std::int32_t>(std::floor(hi[i] * inverse_resolution - 0.5));
  }
  return {a, b};
}

void check_box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double inverse_resolution) {
  if (!lo.allFinite() || !hi.allFinite() || !in_map_range(lo, inverse_resolution) ||
      !in_map_range(hi, inverse_resolution)) {
    throw InputError("box query: corners must be finite and inside the map's range");
  }
}

}  // namespace

float OccupancyMap::log_odds_at_level(const VoxelKey& key, int level) const {
  if (level < 0 || level > kMaxQueryLevel) {
    throw InputError("query level must lie in [0, " + std::to_string(kMaxQueryLevel) + "], got " +
                     std::to_string(level));
  }
  if (level == 0) return log_odds(key);
  const std::int32_t mask = ~((std::int32_t{1} << level) - 1);
  const VoxelKey lo{key.x & mask, key.y & mask, key.z & mask};
  const std::int32_t edge = std::int32_t{1} << level;
  float best = kUnknownLogOdds;
  if (level <= 3) {
    const std::uint32_t b = find_block(block_of(lo));
    if (b == BlockIndex::kMissing) return kUnknownLogOdds;
    const Block& block = blocks_[b];
    for (std::int32_t z = lo.z; z < lo.z + edge; ++z) {
      for (std::int32_t y = lo.y; y < lo.y + edge; ++y) {
        for (std::int32_t x = lo.x; x < lo.x + edge; ++x) {
          const VoxelKey k{x, y, z};
          best = max_known(best, child_value(block, child_of(k), voxel_of(k)));
        }
      }
    }
    return best;
  }
  const std::int32_t blocks = edge / kBlockEdge;
  const VoxelKey first = block_of(lo);
  for (std::int32_t z = 0; z < blocks; ++z) {
    for (std::int32_t y = 0; y < blocks; ++y) {
      for (std::int32_t x = 0; x < blocks; ++x) {
        const std::uint32_t b = find_block({first.x + x, first.y + y, first.z + z});
        if (b == BlockIndex::kMissing) continue;
        for (int c = 0; c < kBlockChildren; ++c) {
          const Block& block = blocks_[b];
          if (block.dense[c] == kUniform) {
            best = max_known(best, block.uniform[c]);
          } else {
            for (float v : dense_[block.dense[c]]) best = max_known(best, v);
          }
        }
      }
    }
  }
  return best;
}

// Calls count(state, n) for the voxels of [lo, hi] (inclusive keys), n at a time.
template <class Count>
void OccupancyMap::visit_box_voxels(const VoxelKey& lo, const VoxelKey& hi, Count&& count) const {
  if (lo.x > hi.x || lo.y > hi.y || lo.z > hi.z) return;
  const VoxelKey blo = block_of(lo), bhi = block_of(hi);
  for (std::int32_t bz = blo.z; bz <= bhi.z; ++bz) {
    for (std::int32_t by = blo.y; by <= bhi.y; ++by) {
      for (std::int32_t bx = blo.x; bx <= bhi.x; ++bx) {
        const std::uint32_t b = find_block({bx, by, bz});
        for (int c = 0; c < kBlockChildren; ++c) {
          const VoxelKey first = voxel_in_child({bx, by, bz}, c, 0);
          VoxelKey a, e;  // the child's voxels inside the box
          for (int i = 0; i < 3; ++i) {
            a[i] = std::max(first[i], lo[i]);
            e[i] = std::min(first[i] + kChildEdge - 1, hi[i]);
          }
          if (a.x > e.x || a.y > e.y || a.z > e.z) continue;
          const std::uint64_t n = static_cast<std::uint64_t>(e.x - a.x + 1) *
                                  static_cast<std::uint64_t>(e.y - a.y + 1) *
                                  static_cast<std::uint64_t>(e.z - a.z + 1);
          if (b == BlockIndex::kMissing || blocks_[b].dense[c] == kUniform) {
            count(b == BlockIndex::kMissing ? VoxelState::kUnknown
                                            : model_.classify(blocks_[b].uniform[c]),
                  n);
            continue;
          }
          const Child& values = dense_[blocks_[b].dense[c]];
          for (std::int32_t z = a.z; z <= e.z; ++z) {
            for (std::int32_t y = a.y; y <= e.y; ++y) {
              for (std::int32_t x = a.x; x <= e.x; ++x)
                count(model_.classify(values[voxel_of({x, y, z})]), 1);
            }
          }
        }
      }
    }
  }
}

BoxCounts OccupancyMap::count_in_box(const Eigen::AlignedBox3d& box_world) const {
  check_box(box_world.min(), box_world.max(), inverse_resolution_);
  const auto [lo, hi] = center_range(box_world.min(), box_world.max(), inverse_resolution_);
  BoxCounts counts;
  visit_box_voxels(lo, hi, [&](VoxelState s, std::uint64_t n) {
    (s == VoxelState::kFree       ? counts.free
     : s == VoxelState::kOccupied ? counts.occupied
                                  : counts.unknown) += n;
  });
  return counts;
}

BoxCounts OccupancyMap::count_in_box(const OrientedBox& box) const {
  const Eigen::Matrix3d world_from_box = box.world_from_box.rotation_matrix();
  const Eigen::Vector3d reach = world_from_box.cwiseAbs() * box.half_extents_m;
  const Eigen::Vector3d center = box.world_from_box.translation();
  check_box(center - reach, center + reach, inverse_resolution_);
  const auto [lo, hi] = center_range(center - reach, center + reach, inverse_resolution_);
  const Rigid3d box_from_world = box.world_from_box.inverse();
  const Eigen::Vector3d limit = box.half_extents_m + Eigen::Vector3d::Constant(1e-9);
  BoxCounts counts;
  for (std::int32_t z = lo.z; z <= hi.z; ++z) {
    for (std::int32_t y = lo.y; y <= hi.y; ++y) {
      for (std::int32_t x = lo.x; x <= hi.x; ++x) {
        const VoxelKey k{x, y, z};
        const Eigen::Vector3d p_box = box_from_world * center_of(k, resolution());
        if ((p_box.cwiseAbs().array() > limit.array()).any()) continue;
        const VoxelState s = state(k);
        (s == VoxelState::kFree       ? counts.free
         : s == VoxelState::kOccupied ? counts.occupied
                                      : counts.unknown) += 1;
      }
    }
  }
  return counts;
}

std::vector<Leaf> OccupancyMap::leaves(std::optional<VoxelState> only,
                                       const std::optional<Eigen::AlignedBox3d>& within) const {
  std::vector<Leaf> out;
  const double res = resolution();
  const auto keep = [&](const Leaf& leaf) {
    if (!is_known(leaf.log_odds) || (only && leaf.state != *only)) return;
    if (within) {
      const Eigen::Vector3d lo =
          Eigen::Vector3d(leaf.min_key.x, leaf.min_key.y, leaf.min_key.z) * res;
      const Eigen::AlignedBox3d cube(lo, lo + Eigen::Vector3d::Constant(leaf.size_m(res)));
      if (!cube.intersects(*within)) return;
    }
    out.push_back(leaf);
  };
  for (std::size_t i = 0; i < blocks_.size(); ++i) {
    const Block& b = blocks_[i];
    const VoxelKey& coords = block_coords_[i];
    const bool whole =
        std::all_of(b.dense.begin(), b.dense.end(),
                    [](std::uint32_t d) { return d == kUniform; }) &&
        std::all_of(b.uniform.begin(), b.uniform.end(), [&](float v) { return v == b.uniform[0]; });
    if (whole) {
      keep({voxel_in_child(coords, 0, 0), 3, b.uniform[0], model_.classify(b.uniform[0])});
      continue;
    }
    for (int c = 0; c < kBlockChildren; ++c) {
      if (b.dense[c] == kUniform) {
        keep({voxel_in_child(coords, c, 0), 2, b.uniform[c], model_.classify(b.uniform[c])});
        continue;
      }
      const Child& values = dense_[b.dense[c]];
      for (int v = 0; v < kChildVoxels; ++v)
        keep({voxel_in_child(coords, c, v), 0, values[v], model_.classify(values[v])});
    }
  }
  return out;
}

std::optional<RayHit> OccupancyMap::cast_ray(const Eigen::Vector3d& origin_world,
                                             const Eigen::Vector3d& direction,
                                             double max_range_m) const {
  if (!origin_world.allFinite() || !direction.allFinite() || direction.norm() == 0.0 ||
      !(max_range_m > 0.0) || !std::isfinite(max_range_m)) {
    throw InputError(
        "cast_ray: origin and direction must be finite, direction non-zero, max range positive");
  }
  const Eigen::Vector3d unit = direction.normalized();
  const Eigen::Vector3d end = origin_world + unit * max_range_m;
  if (!in_map_range(origin_world, inverse_resolution_) || !in_map_range(end, inverse_resolution_)) {
    throw InputError("cast_ray: the ray leaves the map's addressable range");
  }
  const VoxelKey origin_key = key(origin_world);
  std::optional<RayHit> hit;
  const auto test = [&](const VoxelKey& k) {
    if (state(k) != VoxelState::kOccupied) return true;
    hit = RayHit{k, center_of(k, resolution()), 0.0};
    return false;
  };
  traverse_segment(origin_world, end, resolution(), test);
  if (!hit && test(key(end))) return std::nullopt;
  if (!(hit->key == origin_key)) {
    // Entry distance: the largest slab entry of the ray into the hit voxel.
    double t_enter = 0.0;
    for (int i = 0; i < 3; ++i) {
      if (unit[i] == 0.0) continue;
      const double face = (hit->key[i] + (unit[i] > 0.0 ? 0.0 : 1.0)) * resolution();
      t_enter = std::max(t_enter, (face - origin_world[i]) / unit[i]);
    }
    hit->distance_m = t_enter;
  }
  return hit;
}

}  // namespace minemap::occupancy
