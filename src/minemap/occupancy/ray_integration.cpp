// Scan integration with OctoMap's insertPointCloud semantics: the union of all rays of a
// scan is marked first (endpoints occupied, then traversed voxels free unless occupied),
// then each marked voxel is updated exactly once. Marking writes only 0 -> mark into a
// per-scan byte grid, so the parallel result does not depend on the schedule.

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <atomic>
#include <bit>

#include "minemap/occupancy/occupancy_map.hpp"
#include "minemap/occupancy/ray_traversal.hpp"

namespace minemap::occupancy {

namespace {

// Marks of the per-scan grid.
constexpr std::uint8_t kMarkFree = 1;
constexpr std::uint8_t kMarkOccupied = 2;
// Scans whose bounding box holds more voxels than this are marked sparsely.
constexpr std::size_t kMaxDenseScanVoxels = std::size_t{1} << 27;

struct PreparedRay {
  Eigen::Vector3d origin;
  Eigen::Vector3d end;  // the endpoint, or the point at max range
  bool hit = false;     // the end is an obstacle
  bool valid = false;
};

struct KeyBox {
  VoxelKey lo{std::numeric_limits<std::int32_t>::max(), std::numeric_limits<std::int32_t>::max(),
              std::numeric_limits<std::int32_t>::max()};
  VoxelKey hi{std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::min(),
              std::numeric_limits<std::int32_t>::min()};
  void extend(const VoxelKey& k) {
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::min(lo[i], k[i]);
      hi[i] = std::max(hi[i], k[i]);
    }
  }
  void extend(const KeyBox& o) {
    extend(o.lo);
    extend(o.hi);
  }
};

// Clips to max range and rejects what cannot be addressed; fills bounds.
template <class RayAt>
std::vector<PreparedRay> prepare_rays(std::size_t n, RayAt&& ray_at, const OccupancyConfig& config,
                                      KeyBox& bounds, IntegrationStats& stats) {
  std::vector<PreparedRay> rays(n);
  const double inverse = 1.0 / config.resolution_m;
  const double max_range = config.max_range_m;
  using Counts = std::pair<std::size_t, std::size_t>;  // beyond range, rejected
  struct Reduced {
    KeyBox box;
    Counts counts{0, 0};
  };
  const Reduced total = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, 4096), Reduced{},
      [&](const tbb::blocked_range<std::size_t>& r, Reduced acc) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          const Ray ray = ray_at(i);
          PreparedRay& p = rays[i];
          p.origin = ray.origin_world;
          const Eigen::Vector3d delta = ray.end_world - ray.origin_world;
          const double length = delta.norm();
          p.hit = max_range <= 0.0 || length <= max_range;
          p.end = p.hit ? ray.end_world
                        : Eigen::Vector3d(ray.origin_world + delta * (max_range / length));
          p.valid = std::isfinite(length) && in_map_range(p.origin, inverse) &&
                    in_map_range(p.end, inverse);
          if (!p.valid) {
            ++acc.counts.second;
            continue;
          }
          if (!p.hit) ++acc.counts.first;
          acc.box.extend(key_of(p.origin, inverse));
          acc.box.extend(key_of(p.end, inverse));
        }
        return acc;
      },
      [](Reduced a, const Reduced& b) {
        a.box.extend(b.box);
        a.counts.first += b.counts.first;
        a.counts.second += b.counts.second;
        return a;
      });
  bounds = total.box;
  stats.rays_beyond_range = total.counts.first;
  stats.rays_rejected = total.counts.second;
  stats.rays = n - total.counts.second;
  return rays;
}

// Marks of one scan over its block-aligned bounding box, one byte per voxel.
class DenseScanGrid {
 public:
  explicit DenseScanGrid(const KeyBox& box) {
    for (int i = 0; i < 3; ++i) {
      lo_[i] = ((box.lo[i] - 1) >> 3) << 3;  // one voxel of margin for rounding at ray ends
      const std::int64_t hi = ((static_cast<std::int64_t>(box.hi[i]) + 1 + 8) >> 3) << 3;
      blocks_[i] = static_cast<std::size_t>((hi - lo_[i]) / kBlockEdge);
      size_[i] = blocks_[i] * kBlockEdge;
    }
    marks_.assign(size_[0] * size_[1] * size_[2], 0);
  }
  static std::size_t voxels(const KeyBox& box) {
    std::size_t n = 1;
    for (int i = 0; i < 3; ++i) n *= static_cast<std::size_t>(box.hi[i] - box.lo[i] + 18);
    return n;
  }
  // One ray's walk on the grid's linear index. The DDA from the origin's voxel takes
  // exactly the Manhattan distance between the two voxels in steps, so the walk needs
  // no key comparisons.
  struct Walk {
    std::size_t index = 0;
    int steps = 0;
    double t[3] = {0, 0, 0}, t_delta[3] = {0, 0, 0};
    std::ptrdiff_t delta[3] = {0, 0, 0};
  };
  [[nodiscard]] Walk start_walk(const Eigen::Vector3d& origin, const Eigen::Vector3d& end,
                                double resolution) const {
    const double inverse = 1.0 / resolution;
    const VoxelKey key = key_of(origin, inverse), end_key = key_of(end, inverse);
    const Eigen::Vector3d direction = (end - origin).normalized();
    const std::ptrdiff_t stride[3] = {1, static_cast<std::ptrdiff_t>(size_[0]),
                                      static_cast<std::ptrdiff_t>(size_[0] * size_[1])};
    Walk w;
    w.index = linear(key);
    for (int i = 0; i < 3; ++i) {
      w.steps += std::abs(end_key[i] - key[i]);
      const int step = direction[i] > 0.0 ? 1 : direction[i] < 0.0 ? -1 : 0;
      w.delta[i] = step * stride[i];
      if (step != 0) {
        w.t[i] = ((key[i] + (step > 0 ? 1.0 : 0.0)) * resolution - origin[i]) / direction[i];
        w.t_delta[i] = resolution / std::abs(direction[i]);
      } else {
        w.t[i] = w.t_delta[i] = std::numeric_limits<double>::max();
      }
    }
    return w;
  }
  // Marks the voxels of one walk free, as traverse_segment visits them. The walk's state
  // stays in registers and the next axis is chosen without branches (it is unpredictable).
  void mark_free(const Walk& walk) {
    const std::size_t size = marks_.size();
    std::uint8_t* marks = marks_.data();
    std::size_t index = walk.index;
    double tx = walk.t[0], ty = walk.t[1], tz = walk.t[2];
    for (int n = 0; n < walk.steps; ++n) {
      if (index < size) {
        std::atomic_ref<std::uint8_t> cell(marks[index]);
        if (cell.load(std::memory_order_relaxed) == 0) {
          cell.store(kMarkFree, std::memory_order_relaxed);
        }
      }
      // traverse_segment's tie rule: x if strictly first, else y if before z, else z.
      const bool x_before_y = tx < ty;
      const bool step_x = x_before_y && tx < tz;
      const bool step_y = !x_before_y && ty < tz;
      const bool step_z = !step_x && !step_y;
      index += static_cast<std::size_t>(step_x   ? walk.delta[0]
                                        : step_y ? walk.delta[1]
                                                 : walk.delta[2]);
      tx += step_x ? walk.t_delta[0] : 0.0;
      ty += step_y ? walk.t_delta[1] : 0.0;
      tz += step_z ? walk.t_delta[2] : 0.0;
    }
  }
  void mark_occupied(const VoxelKey& k) {
    const std::size_t index = linear(k);
    if (index < marks_.size()) {
      std::atomic_ref<std::uint8_t>(marks_[index]).store(kMarkOccupied, std::memory_order_relaxed);
    }
  }
  // The marked blocks, in grid order.
  std::vector<OccupancyMap::BlockMarks> collect() const;

 private:
  // Wraps to a huge value outside the grid (only ever by rounding at a ray's end).
  [[nodiscard]] std::size_t linear(const VoxelKey& k) const {
    const auto x = static_cast<std::size_t>(k.x - lo_[0]),
               y = static_cast<std::size_t>(k.y - lo_[1]),
               z = static_cast<std::size_t>(k.z - lo_[2]);
    if (x >= size_[0] || y >= size_[1] || z >= size_[2])
      return std::numeric_limits<std::size_t>::max();
    return (z * size_[1] + y) * size_[0] + x;
  }
  std::array<std::int32_t, 3> lo_{};
  std::array<std::size_t, 3> blocks_{}, size_{};
  std::vector<std::uint8_t> marks_;
};

std::vector<OccupancyMap::BlockMarks> DenseScanGrid::collect() const {
  const std::size_t n = blocks_[0] * blocks_[1] * blocks_[2];
  std::vector<OccupancyMap::BlockMarks> all(n);
  std::vector<std::uint8_t> used(n, 0);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, n, 64), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t b = r.begin(); b < r.end(); ++b) {
          const std::size_t bx = b % blocks_[0], by = (b / blocks_[0]) % blocks_[1],
                            bz = b / (blocks_[0] * blocks_[1]);
          OccupancyMap::BlockMarks& m = all[b];
          bool any = false;
          for (int z = 0; z < kBlockEdge; ++z) {
            for (int y = 0; y < kBlockEdge; ++y) {
              const std::uint8_t* row =
                  &marks_[((bz * 8 + z) * size_[1] + by * 8 + y) * size_[0] + bx * 8];
              for (int x = 0; x < kBlockEdge; ++x) {
                if (row[x] == 0) continue;
                any = true;
                const int child = (x >> 2) | ((y >> 2) << 1) | ((z >> 2) << 2);
                const std::uint64_t bit = std::uint64_t{1}
                                          << ((x & 3) | ((y & 3) << 2) | ((z & 3) << 4));
                (row[x] == kMarkOccupied ? m.occupied : m.free)[child] |= bit;
              }
            }
          }
          if (any) {
            used[b] = 1;
            m.block = {
                static_cast<std::int32_t>(lo_[0] / kBlockEdge + static_cast<std::int32_t>(bx)),
                static_cast<std::int32_t>(lo_[1] / kBlockEdge + static_cast<std::int32_t>(by)),
                static_cast<std::int32_t>(lo_[2] / kBlockEdge + static_cast<std::int32_t>(bz))};
          }
        }
      });
  std::vector<OccupancyMap::BlockMarks> marked;
  for (std::size_t b = 0; b < n; ++b) {
    if (used[b]) marked.push_back(all[b]);
  }
  return marked;
}

// Marks of a scan too large for a dense grid: a hash of blocks, filled serially.
class SparseScanMarks {
 public:
  void mark(const VoxelKey& k, bool occupied) {
    const VoxelKey block = block_of(k);
    if (marks_.empty() || !(marks_[last_].block == block)) {
      const std::uint64_t packed = (static_cast<std::uint64_t>(block.x & 0x1fffff) << 42) |
                                   (static_cast<std::uint64_t>(block.y & 0x1fffff) << 21) |
                                   static_cast<std::uint64_t>(block.z & 0x1fffff);
      last_ = index_.insert(packed, static_cast<std::uint32_t>(marks_.size()));
      if (last_ == marks_.size()) marks_.push_back({block, {}, {}});
    }
    OccupancyMap::BlockMarks& m = marks_[last_];
    const std::uint64_t bit = std::uint64_t{1} << voxel_of(k);
    const int c = child_of(k);
    if (occupied) {
      m.occupied[c] |= bit;
      m.free[c] &= ~bit;
    } else if ((m.occupied[c] & bit) == 0) {
      m.free[c] |= bit;
    }
  }
  std::vector<OccupancyMap::BlockMarks> take() { return std::move(marks_); }

 private:
  BlockIndex index_;
  std::vector<OccupancyMap::BlockMarks> marks_;
  std::uint32_t last_ = 0;
};

std::vector<OccupancyMap::BlockMarks> mark_scan(const std::vector<PreparedRay>& rays,
                                                const KeyBox& box, double resolution) {
  const double inverse = 1.0 / resolution;
  if (DenseScanGrid::voxels(box) > kMaxDenseScanVoxels) {
    SparseScanMarks marks;
    for (const PreparedRay& r : rays) {
      if (r.valid && r.hit) marks.mark(key_of(r.end, inverse), true);
    }
    for (const PreparedRay& r : rays) {
      if (!r.valid) continue;
      traverse_segment(r.origin, r.end, resolution, [&](const VoxelKey& k) {
        marks.mark(k, false);
        return true;
      });
    }
    return marks.take();
  }
  DenseScanGrid grid(box);
  const tbb::blocked_range<std::size_t> all(0, rays.size(), 1024);
  tbb::parallel_for(all, [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      if (rays[i].valid && rays[i].hit) grid.mark_occupied(key_of(rays[i].end, inverse));
    }
  });
  tbb::parallel_for(all, [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      if (rays[i].valid) grid.mark_free(grid.start_walk(rays[i].origin, rays[i].end, resolution));
    }
  });
  return grid.collect();
}

}  // namespace

IntegrationStats OccupancyMap::integrate_rays(std::span<const Ray> rays) {
  IntegrationStats stats;
  KeyBox box;
  const std::vector<PreparedRay> prepared = prepare_rays(
      rays.size(), [&](std::size_t i) { return rays[i]; }, config_, box, stats);
  if (stats.rays == 0) return stats;
  std::vector<BlockMarks> marks = mark_scan(prepared, box, config_.resolution_m);
  apply_marks(marks, stats);
  return stats;
}

IntegrationStats OccupancyMap::integrate_scan(std::span<const Eigen::Vector3f> points_world,
                                              const Eigen::Vector3d& origin_world) {
  IntegrationStats stats;
  KeyBox box;
  const std::vector<PreparedRay> prepared = prepare_rays(
      points_world.size(),
      [&](std::size_t i) {
        return Ray{origin_world, points_world[i].cast<double>()};
      },
      config_, box, stats);
  if (stats.rays == 0) return stats;
  std::vector<BlockMarks> marks = mark_scan(prepared, box, config_.resolution_m);
  apply_marks(marks, stats);
  return stats;
}

IntegrationStats OccupancyMap::integrate_depth(const cv::Mat& depth_m, const cloud::RayGrid& rays,
                                               const Rigid3d& world_from_camera) {
  cloud::BackprojectionConfig backprojection;
  backprojection.min_depth_m = 0.0f;
  PointCloud points_camera = cloud::backproject(depth_m, rays, backprojection);
  const Eigen::Matrix3f rotation = world_from_camera.rotation_matrix().cast<float>();
  const Eigen::Vector3f translation = world_from_camera.translation().cast<float>();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points_camera.size(), 8192),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i < r.end(); ++i) {
                        points_camera.points[i] = rotation * points_camera.points[i] + translation;
                      }
                    });
  return integrate_scan(points_camera.points, world_from_camera.translation());
}

}  // namespace minemap::occupancy
