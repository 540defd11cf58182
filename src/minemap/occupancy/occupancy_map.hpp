#pragma once
// The feasible-domain map: log-odds voxels in hashed 8^3 blocks, each split into eight
// 4^3 children that are stored densely or, when uniform, as one value (a pruned node).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <span>
#include <vector>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/geometry/point_cloud.hpp"
#include "minemap/geometry/rigid3.hpp"
#include "minemap/occupancy/block_index.hpp"
#include "minemap/occupancy/occupancy_config.hpp"
#include "minemap/occupancy/voxel_key.hpp"

namespace minemap::occupancy {

inline constexpr int kBlockEdge = 8;       // voxels along a block's edge (octree level 3)
inline constexpr int kChildEdge = 4;       // voxels along a child's edge (octree level 2)
inline constexpr int kChildVoxels = 64;    // voxels in a child
inline constexpr int kBlockChildren = 8;   // children in a block
inline constexpr int kMaxQueryLevel = 16;  // coarsest level of multi-resolution queries

// A segment measured by a sensor: free space from origin to end, an obstacle at end.
struct Ray {
  Eigen::Vector3d origin_world;
  Eigen::Vector3d end_world;
};

struct IntegrationStats {
  std::size_t rays = 0;               // rays integrated
  std::size_t rays_beyond_range = 0;  // of those, rays that only carved free space
  std::size_t rays_rejected = 0;      // non-finite or outside the addressable range
  std::size_t voxels_hit = 0;         // voxels updated as occupied (once each)
  std::size_t voxels_missed = 0;      // voxels updated as free (once each)
  std::size_t blocks_touched = 0;
};

// Voxel counts inside a box, by state; unobserved voxels count as unknown.
struct BoxCounts {
  std::uint64_t free = 0, occupied = 0, unknown = 0;
  [[nodiscard]] std::uint64_t total() const { return free + occupied + unknown; }
  [[nodiscard]] bool all_free() const { return occupied == 0 && unknown == 0; }
  [[nodiscard]] bool any_occupied() const { return occupied > 0; }
  [[nodiscard]] double unknown_fraction() const {
    return total() == 0 ? 0.0 : static_cast<double>(unknown) / static_cast<double>(total());
  }
  friend bool operator==(const BoxCounts&, const BoxCounts&) = default;
};

// A box with its own frame: points p_box with |p_box| <= half_extents_m per axis.
struct OrientedBox {
  Rigid3d world_from_box;
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Zero();
};

// A leaf of the octree view: a cube of 2^level voxels along each edge with one value.
struct Leaf {
  VoxelKey min_key;  // its lowest voxel
  int level = 0;     // 0 (voxel), 2 (uniform child) or 3 (uniform block)
  float log_odds = 0.0f;
  VoxelState state = VoxelState::kUnknown;
  [[nodiscard]] double size_m(double resolution) const { return resolution * (1 << level); }
  [[nodiscard]] Eigen::Vector3d center(double resolution) const {
    return (Eigen::Vector3d(min_key.x, min_key.y, min_key.z) +
            Eigen::Vector3d::Constant(0.5 * (1 << level))) *
           resolution;
  }
};

struct RayHit {
  VoxelKey key;
  Eigen::Vector3d center_world;
  double distance_m = 0.0;  // from the origin to where the ray enters the voxel
};

struct MapStats {
  std::size_t blocks = 0, dense_children = 0, uniform_children = 0;
  std::uint64_t free_voxels = 0, occupied_voxels = 0, uncertain_voxels = 0;  // known voxels
  std::size_t leaves = 0;                                                    // of the octree view
  std::size_t memory_bytes = 0;
};

// One block's contents, for serialization: each child is dense (64 values, x fastest,
// then y, then z) or uniform.
struct BlockData {
  VoxelKey block;  // block coordinates (voxel coordinates / 8)
  std::array<float, kBlockChildren> uniform{};
  std::array<const float*, kBlockChildren> dense{};  // nullptr: the child is uniform
};

class OccupancyMap {
 public:
  // Throws InputError when the config is invalid.
  explicit OccupancyMap(OccupancyConfig config = {});

  [[nodiscard]] const OccupancyConfig& config() const { return config_; }
  [[nodiscard]] double resolution() const { return config_.resolution_m; }
  [[nodiscard]] const LogOddsModel& model() const { return model_; }

  // OctoMap's insertPointCloud: every voxel updated at most once, occupied over free.
  IntegrationStats integrate_scan(std::span<const Eigen::Vector3f> points_world,
                                  const Eigen::Vector3d& origin_world);
  IntegrationStats integrate_scan(const PointCloud& points_world,
                                  const Eigen::Vector3d& origin_world) {
    return integrate_scan(points_world.points, origin_world);
  }
  // A depth image (CV_32FC1, metres along z, <= 0 or non-finite: no return) seen from a pose.
  IntegrationStats integrate_depth(const cv::Mat& depth_m, const cloud::RayGrid& rays,
                                   const Rigid3d& world_from_camera);
  // Rays with their own origins, integrated as one scan.
  IntegrationStats integrate_rays(std::span<const Ray> rays);

  [[nodiscard]] float log_odds(const VoxelKey& key) const;  // kUnknownLogOdds if unobserved
  [[nodiscard]] VoxelKey key(const Eigen::Vector3d& point_world) const {
    return key_of(point_world, inverse_resolution_);
  }
  [[nodiscard]] VoxelState state(const VoxelKey& key) const {
    return model_.classify(log_odds(key));
  }
  [[nodiscard]] VoxelState state(const Eigen::Vector3d& point_world) const {
    return state(key(point_world));
  }
  [[nodiscard]] std::optional<double> probability(const Eigen::Vector3d& point_world) const;
  // Multi-resolution: the largest known log-odds in the aligned cube of 2^level voxels
  // containing the key (OctoMap's inner-node value), kUnknownLogOdds if none is known.
  [[nodiscard]] float log_odds_at_level(const VoxelKey& key, int level) const;
  [[nodiscard]] VoxelState state_at_level(const Eigen::Vector3d& point_world, int level) const {
    return model_.classify(log_odds_at_level(key(point_world), level));
  }

  // Voxels whose centres lie inside the box.
  [[nodiscard]] BoxCounts count_in_box(const Eigen::AlignedBox3d& box_world) const;
  [[nodiscard]] BoxCounts count_in_box(const OrientedBox& box) const;
  // Known leaves of the octree view, optionally of one state and overlapping a box.
  [[nodiscard]] std::vector<Leaf> leaves(
      std::optional<VoxelState> only = std::nullopt,
      const std::optional<Eigen::AlignedBox3d>& within = std::nullopt) const;
  // The first occupied voxel along the ray within max_range_m; unknown space is passed.
  [[nodiscard]] std::optional<RayHit> cast_ray(const Eigen::Vector3d& origin_world,
                                               const Eigen::Vector3d& direction,
                                               double max_range_m) const;
  // Voxels whose state changed since the last call, sorted and unique.
  [[nodiscard]] std::vector<VoxelKey> take_changes();

  // Sets one voxel (import); the value is stored as given.
  void set_log_odds(const VoxelKey& key, float value);
  // Sets the aligned cube of 2^level voxels along each edge whose lowest voxel is lo.
  void set_cube(const VoxelKey& lo, int level, float value);
  // Replaces one block's children (file loading, re-placed map regions); dense children are
  // copied. With track_changes, the voxels whose state changes are recorded.
  void set_block(const BlockData& data);
  // Collapses every dense child whose 64 values are equal. Integration does this itself
  // for the blocks it touches.
  void prune();
  // OctoMap's toMaxLikelihood: occupied voxels to clamp_max, free ones to clamp_min
  // (uncertain ones stay), then prune.
  void compress_max_likelihood();

  [[nodiscard]] std::size_t block_count() const { return blocks_.size(); }
  [[nodiscard]] BlockData block(std::size_t index) const;
  // The block at block coordinates (voxel coordinates / 8); nullopt if none is stored.
  [[nodiscard]] std::optional<BlockData> find_block_data(const VoxelKey& block_coords) const;
  [[nodiscard]] MapStats stats() const;
  // Every byte this map holds on the heap and in itself (excluding allocator overhead).
  [[nodiscard]] std::size_t memory_bytes() const;

  // Calls visit(key, log_odds) for every known voxel, block by block.
  template <class Visit>
  void for_each_known_voxel(Visit&& visit) const;

  // Per-scan marks of one block: bit i of occupied[c] / free[c] is voxel i of child c.
  struct BlockMarks {
    VoxelKey block;
    std::array<std::uint64_t, kBlockChildren> occupied{};
    std::array<std::uint64_t, kBlockChildren> free{};
  };

 private:
  static constexpr std::uint32_t kUniform = ~std::uint32_t{0};
  struct Block {
    std::array<float, kBlockChildren> uniform;
    std::array<std::uint32_t, kBlockChildren> dense;  // index into dense_, or kUniform
  };
  using Child = std::array<float, kChildVoxels>;
  // Dense children in chunks of fixed capacity, so that memory grows linearly with the
  // map instead of doubling as one vector would.
  class ChildPool {
   public:
    static constexpr std::uint32_t kChunk = 4096;  // 1 MiB of children
    Child& operator[](std::uint32_t i) { return chunks_[i / kChunk][i % kChunk]; }
    const Child& operator[](std::uint32_t i) const { return chunks_[i / kChunk][i % kChunk]; }
    std::uint32_t push() {
      if (chunks_.empty() || chunks_.back().size() == kChunk) {
        chunks_.emplace_back();
        chunks_.back().reserve(kChunk);
      }
      chunks_.back().emplace_back();
      return static_cast<std::uint32_t>((chunks_.size() - 1) * kChunk + chunks_.back().size() - 1);
    }
    [[nodiscard]] std::size_t memory_bytes() const {
      std::size_t bytes = chunks_.capacity() * sizeof(std::vector<Child>);
      for (const auto& chunk : chunks_) bytes += chunk.capacity() * sizeof(Child);
      return bytes;
    }

   private:
    std::vector<std::vector<Child>> chunks_;
  };

  static std::uint64_t pack(const VoxelKey& block);
  [[nodiscard]] std::uint32_t find_block(const VoxelKey& block) const {
    return index_.find(pack(block));
  }
  std::uint32_t get_or_create_block(const VoxelKey& block);
  std::uint32_t allocate_child();
  void release_child(std::uint32_t index);
  [[nodiscard]] float child_value(const Block& b, int child, int voxel) const {
    return b.dense[child] == kUniform ? b.uniform[child] : dense_[b.dense[child]][voxel];
  }
  template <class Source>
  IntegrationStats integrate_source(const Source& source);  // ray_integration.cpp
  void apply_marks(std::vector<BlockMarks>& marks, IntegrationStats& stats);
  void collapse_if_uniform(Block& b, int child);
  template <class Count>
  void visit_box_voxels(const VoxelKey& lo, const VoxelKey& hi, Count&& count) const;

  OccupancyConfig config_;
  LogOddsModel model_;
  double inverse_resolution_ = 0.0;
  std::vector<Block> blocks_;
  std::vector<VoxelKey> block_coords_;
  BlockIndex index_;
  ChildPool dense_;
  std::vector<std::uint32_t> free_dense_;
  std::vector<VoxelKey> changes_;
};

// Voxel i of a child, and a voxel's child and index inside its block.
[[nodiscard]] inline VoxelKey voxel_in_child(const VoxelKey& block, int child, int voxel) {
  return {block.x * kBlockEdge + (child & 1) * kChildEdge + (voxel & 3),
          block.y * kBlockEdge + ((child >> 1) & 1) * kChildEdge + ((voxel >> 2) & 3),
          block.z * kBlockEdge + ((child >> 2) & 1) * kChildEdge + ((voxel >> 4) & 3)};
}
[[nodiscard]] inline VoxelKey block_of(const VoxelKey& key) {
  return {key.x >> 3, key.y >> 3, key.z >> 3};
}
[[nodiscard]] inline int child_of(const VoxelKey& key) {
  return ((key.x >> 2) & 1) | (((key.y >> 2) & 1) << 1) | (((key.z >> 2) & 1) << 2);
}
[[nodiscard]] inline int voxel_of(const VoxelKey& key) {
  return (key.x & 3) | ((key.y & 3) << 2) | ((key.z & 3) << 4);
}

template <class Visit>
void OccupancyMap::for_each_known_voxel(Visit&& visit) const {
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    const Block& block = blocks_[b];
    for (int c = 0; c < kBlockChildren; ++c) {
      for (int v = 0; v < kChildVoxels; ++v) {
        const float value = child_value(block, c, v);
        if (is_known(value)) visit(voxel_in_child(block_coords_[b], c, v), value);
      }
    }
  }
}

}  // namespace minemap::occupancy
