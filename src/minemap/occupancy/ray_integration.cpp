// Scan integration with OctoMap's insertPointCloud semantics: the union of all rays of a
// scan is marked first (endpoints in an occupied plane, traversed voxels in a free plane;
// a voxel in both is occupied), then each marked voxel is updated exactly once. Marks only
// go 0 -> 1 in per-scan byte planes, so the parallel result does not depend on the
// schedule. Rays are read from their source in each pass (no per-ray buffer: at 307k rays
// per frame its page faults cost more than recomputing a ray's clip).

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <array>
#include <atomic>
#include <bit>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/occupancy/dense_walk.hpp"
#include "minemap/occupancy/occupancy_map.hpp"
#include "minemap/occupancy/ray_traversal.hpp"

namespace minemap::occupancy {

namespace {

// Marks of the per-scan grid.
constexpr std::uint8_t kMarkFree = 1;
// Scans whose bounding box holds more voxels than this are marked sparsely.
constexpr std::size_t kMaxDenseScanVoxels = std::size_t{1} << 27;
// Rays per task of the parallel passes, and walks prepared at once for the lanes.
constexpr std::size_t kRayGrain = 2048;
constexpr std::size_t kWalkBatch = 512;

struct PreparedRay {
  Eigen::Vector3d origin;
  Eigen::Vector3d end;  // the endpoint, or the point at max range
  bool hit = false;     // the end is an obstacle
  bool valid = false;
};

// Clips to max range and rejects what cannot be addressed.
inline PreparedRay prepare(const Ray& ray, double inverse, double max_range) {
  PreparedRay p;
  p.origin = ray.origin_world;
  const Eigen::Vector3d delta = ray.end_world - ray.origin_world;
  const double length = delta.norm();
  p.hit = max_range <= 0.0 || length <= max_range;
  p.end = p.hit ? ray.end_world : Eigen::Vector3d(ray.origin_world + delta * (max_range / length));
  p.valid =
      std::isfinite(length) && in_map_range(p.origin, inverse) && in_map_range(p.end, inverse);
  return p;
}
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

// A scan's rays: size() of them, at(i, ray) false for a ray that does not exist (a depth
// pixel without a return), which no pass counts.
template <class Source>
concept RaySource = requires(const Source& s, std::size_t i, Ray& r) {
  { s.size() } -> std::convertible_to<std::size_t>;
  { s.at(i, r) } -> std::convertible_to<bool>;
};

// The scan's key bounds and its ray counts.
template <RaySource Source>
KeyBox scan_bounds(const Source& source, const OccupancyConfig& config, IntegrationStats& stats) {
  const double inverse = 1.0 / config.resolution_m;
  const double max_range = config.max_range_m;
  struct Reduced {
    KeyBox box;
    std::size_t present = 0, beyond = 0, rejected = 0;
  };
  const Reduced total = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, source.size(), kRayGrain), Reduced{},
      [&](const tbb::blocked_range<std::size_t>& r, Reduced acc) {
        Ray ray;
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          if (!source.at(i, ray)) continue;
          ++acc.present;
          const PreparedRay p = prepare(ray, inverse, max_range);
          if (!p.valid) {
            ++acc.rejected;
            continue;
          }
          if (!p.hit) ++acc.beyond;
          acc.box.extend(key_of(p.origin, inverse));
          acc.box.extend(key_of(p.end, inverse));
        }
        return acc;
      },
      [](Reduced a, const Reduced& b) {
        a.box.extend(b.box);
        a.present += b.present;
        a.beyond += b.beyond;
        a.rejected += b.rejected;
        return a;
      });
  stats.rays_beyond_range = total.beyond;
  stats.rays_rejected = total.rejected;
  stats.rays = total.present - total.rejected;
  return total.box;
}

// Marks of one scan over its block-aligned bounding box, one byte per voxel.
class DenseScanGrid {
 public:
  explicit DenseScanGrid(const KeyBox& box) {
    for (int i = 0; i < 3; ++i) {
      box_.lo[i] = ((box.lo[i] - 1) >> 3) << 3;  // one voxel of margin for rounding at ray ends
      const std::int64_t hi = ((static_cast<std::int64_t>(box.hi[i]) + 1 + 8) >> 3) << 3;
      blocks_[i] = static_cast<std::size_t>((hi - box_.lo[i]) / kBlockEdge);
      box_.size[i] = blocks_[i] * kBlockEdge;
    }
    cells_ = box_.size[0] * box_.size[1] * box_.size[2];
    marks_.assign(cells_ + kWalkPadding, 0);  // absorbs idle lanes of the walk
    hits_.assign(cells_, 0);
  }
  static std::size_t voxels(const KeyBox& box) {
    std::size_t n = 1;
    for (int i = 0; i < 3; ++i) n *= static_cast<std::size_t>(box.hi[i] - box.lo[i] + 18);
    return n;
  }
  [[nodiscard]] WalkStart start_walk(const Eigen::Vector3d& origin, const Eigen::Vector3d& end,
                                     double resolution) const {
    return occupancy::start_walk(origin, end, resolution, box_);
  }
  // Marks the voxels of the walks free where nothing is marked yet.
  void mark_free(const WalkStart* walks, std::size_t count) {
    walk_free(walks, count, marks_.data(), cells_, kMarkFree);
  }
  // Endpoints live in their own plane, so that a walk and an endpoint marked at once in
  // the same voxel cannot race: occupied wins when the planes are read.
  void mark_occupied(const VoxelKey& k) {
    const std::size_t index = box_.linear(k);
    if (index < cells_)
      std::atomic_ref<std::uint8_t>(hits_[index]).store(1, std::memory_order_relaxed);
  }
  // The marked blocks, in grid order.
  std::vector<OccupancyMap::BlockMarks> collect() const;

 private:
  GridBox box_;
  std::array<std::size_t, 3> blocks_{};
  std::size_t cells_ = 0;
  std::vector<std::uint8_t> marks_;  // free: the walks' marks
  std::vector<std::uint8_t> hits_;   // occupied: the endpoints' marks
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
              const std::size_t row =
                  ((bz * 8 + z) * box_.size[1] + by * 8 + y) * box_.size[0] + bx * 8;
              const std::uint8_t* free = &marks_[row];
              const std::uint8_t* hit = &hits_[row];
              for (int x = 0; x < kBlockEdge; ++x) {
                if ((free[x] | hit[x]) == 0) continue;
                any = true;
                const int child = (x >> 2) | ((y >> 2) << 1) | ((z >> 2) << 2);
                const std::uint64_t bit = std::uint64_t{1}
                                          << ((x & 3) | ((y & 3) << 2) | ((z & 3) << 4));
                (hit[x] != 0 ? m.occupied : m.free)[child] |= bit;
              }
            }
          }
          if (any) {
            used[b] = 1;
            m.block = {
                static_cast<std::int32_t>(box_.lo[0] / kBlockEdge + static_cast<std::int32_t>(bx)),
                static_cast<std::int32_t>(box_.lo[1] / kBlockEdge + static_cast<std::int32_t>(by)),
                static_cast<std::int32_t>(box_.lo[2] / kBlockEdge + static_cast<std::int32_t>(bz))};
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

// Ray i of the source, clipped; false when it does not exist or cannot be addressed.
template <RaySource Source>
bool prepared(const Source& source, std::size_t i, const OccupancyConfig& config, PreparedRay& p) {
  Ray ray;
  if (!source.at(i, ray)) return false;
  p = prepare(ray, 1.0 / config.resolution_m, config.max_range_m);
  return p.valid;
}

// Marks of a scan too large for a dense grid, serially in a hash of blocks.
template <RaySource Source>
std::vector<OccupancyMap::BlockMarks> mark_sparse(const Source& source,
                                                  const OccupancyConfig& config) {
  const double inverse = 1.0 / config.resolution_m;
  SparseScanMarks marks;
  PreparedRay p;
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (prepared(source, i, config, p) && p.hit) marks.mark(key_of(p.end, inverse), true);
  }
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (!prepared(source, i, config, p)) continue;
    traverse_segment(p.origin, p.end, config.resolution_m, [&](const VoxelKey& k) {
      marks.mark(k, false);
      return true;
    });
  }
  return marks.take();
}

// One parallel pass over tiles of rays: each marks its endpoint and walks its free space.
template <RaySource Source>
std::vector<OccupancyMap::BlockMarks> mark_scan(const Source& source, const KeyBox& box,
                                                const OccupancyConfig& config) {
  if (DenseScanGrid::voxels(box) > kMaxDenseScanVoxels) return mark_sparse(source, config);
  const double inverse = 1.0 / config.resolution_m;
  DenseScanGrid grid(box);
  const tbb::blocked_range<std::size_t> all(0, source.size(), kRayGrain);
  tbb::parallel_for(all, [&](const tbb::blocked_range<std::size_t>& r) {
    std::array<WalkStart, kWalkBatch> walks;
    std::size_t n = 0;
    PreparedRay p;
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      if (!prepared(source, i, config, p)) continue;
      if (p.hit) grid.mark_occupied(key_of(p.end, inverse));
      walks[n++] = grid.start_walk(p.origin, p.end, config.resolution_m);
      if (n == walks.size()) {
        grid.mark_free(walks.data(), n);
        n = 0;
      }
    }
    grid.mark_free(walks.data(), n);
  });
  return grid.collect();
}

struct RaySpan {
  std::span<const Ray> rays;
  [[nodiscard]] std::size_t size() const { return rays.size(); }
  bool at(std::size_t i, Ray& ray) const {
    ray = rays[i];
    return true;
  }
};

struct PointScan {
  std::span<const Eigen::Vector3f> points_world;
  Eigen::Vector3d origin_world;
  [[nodiscard]] std::size_t size() const { return points_world.size(); }
  bool at(std::size_t i, Ray& ray) const {
    ray = {origin_world, points_world[i].cast<double>()};
    return true;
  }
};

// A depth image back-projected pixel by pixel as cloud::backproject and moved to the world
// in float as integrate_scan's callers do, without a point cloud in between.
struct DepthScan {
  const cv::Mat& depth_m;
  const cloud::RayGrid& grid;
  Eigen::Matrix3f rotation;
  Eigen::Vector3f translation;
  Eigen::Vector3d origin_world;
  [[nodiscard]] std::size_t size() const { return depth_m.total(); }
  bool at(std::size_t i, Ray& ray) const {
    // 32-bit division: the pixel of a ray is found twice per scan.
    const auto pixel = static_cast<std::uint32_t>(i),
               cols = static_cast<std::uint32_t>(depth_m.cols);
    const auto u = static_cast<int>(pixel % cols), v = static_cast<int>(pixel / cols);
    const float z = depth_m.ptr<float>(v)[u];
    if (!(z > 0.0f && z <= std::numeric_limits<float>::infinity())) return false;
    const Eigen::Vector2f& r = grid.ray(u, v);
    const Eigen::Vector3f p = rotation * Eigen::Vector3f(r.x() * z, r.y() * z, z) + translation;
    ray = {origin_world, p.cast<double>()};
    return true;
  }
};

}  // namespace

template <class Source>
IntegrationStats OccupancyMap::integrate_source(const Source& source) {
  IntegrationStats stats;
  const KeyBox box = scan_bounds(source, config_, stats);
  if (stats.rays == 0) return stats;
  std::vector<BlockMarks> marks = mark_scan(source, box, config_);
  apply_marks(marks, stats);
  return stats;
}

IntegrationStats OccupancyMap::integrate_rays(std::span<const Ray> rays) {
  return integrate_source(RaySpan{rays});
}

IntegrationStats OccupancyMap::integrate_scan(std::span<const Eigen::Vector3f> points_world,
                                              const Eigen::Vector3d& origin_world) {
  return integrate_source(PointScan{points_world, origin_world});
}

IntegrationStats OccupancyMap::integrate_depth(const cv::Mat& depth_m, const cloud::RayGrid& rays,
                                               const Rigid3d& world_from_camera) {
  if (depth_m.type() != CV_32FC1) throw InputError("depth image must be 32-bit float metres");
  if (depth_m.cols != rays.width() || depth_m.rows != rays.height()) {
    throw InputError("depth image is " + std::to_string(depth_m.cols) + "x" +
                     std::to_string(depth_m.rows) + " but the camera is " +
                     std::to_string(rays.width()) + "x" + std::to_string(rays.height()));
  }
  return integrate_source(
      DepthScan{depth_m, rays, world_from_camera.rotation_matrix().cast<float>(),
                world_from_camera.translation().cast<float>(), world_from_camera.translation()});
}

}  // namespace minemap::occupancy
