#pragma once
// The Euclidean distance field (ESDF) of an occupancy map: for every free voxel, the
// exact Euclidean distance from its centre to the centre of the nearest
// obstacle voxel (occupied and, by default, unknown), capped at max_distance_m.
//
// Exactness: distances are computed as integer squared cell distances by separable lower
// envelopes (edt.hpp) over windows that hold every obstacle within the cap, so a full
// build and any sequence of incremental updates give the same values, equal to a
// brute-force search.
//
// Incremental updates (unknown as obstacle, the default) keep the results of the first two
// separable passes per voxel and redo each pass only on the lines where its input changed,
// within the cap of each change (distance_field_update.cpp): the work follows the voxels
// whose distance changes, not the box around the changes.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <unordered_map>
#include <vector>

#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::feasible {

using occupancy::VoxelKey;

struct DistanceFieldConfig {
  double max_distance_m = 2.0;      // distances beyond are reported as this value
  bool unknown_is_obstacle = true;  // unknown voxels are obstacles (the safe default)
  // Throws InputError naming the value when the cap is not positive or exceeds 255 voxels.
  void validate(double resolution_m) const;
};

struct DistanceFieldUpdate {
  std::size_t changed_voxels = 0;
  std::size_t moved_voxels = 0;   // of those, voxels whose obstacle status changed
  std::size_t window_voxels = 0;  // voxels recomputed (box update), or of the lines redone
  std::size_t pass_changes[3] = {0, 0, 0};  // voxels whose x, xy, xyz pass value changed
  std::size_t new_blocks = 0;
};

class DistanceField {
 public:
  static constexpr std::uint16_t kObstacle = 0;
  static constexpr std::uint16_t kBeyond = 0xFFFF;  // farther than the cap

  // Builds the field of the whole map. Throws InputError for a bad config.
  explicit DistanceField(const occupancy::OccupancyMap& map, DistanceFieldConfig config = {});
  // An empty field with the given parameters, for loading from a file.
  DistanceField(double resolution_m, DistanceFieldConfig config);

  // Recomputes what the voxels whose state changed can affect (OccupancyMap::take_changes).
  // Line by line where the field keeps its pass results (built from a map with unknown as
  // obstacle); otherwise over the box of the changes grown by the cap.
  DistanceFieldUpdate update(const occupancy::OccupancyMap& map, std::span<const VoxelKey> changed);

  [[nodiscard]] const DistanceFieldConfig& config() const { return config_; }
  [[nodiscard]] double resolution() const { return resolution_; }
  [[nodiscard]] VoxelKey key(const Eigen::Vector3d& point) const {
    return occupancy::key_of(point, 1.0 / resolution_);
  }

  // Squared distance in voxels, kObstacle at obstacles, kBeyond past the cap; nullopt for
  // a voxel the field does not hold (unknown space when unknown is not an obstacle).
  [[nodiscard]] std::optional<std::uint16_t> squared_cells(const VoxelKey& key) const;
  // Metres from the voxel's centre to the nearest obstacle centre; the cap past it.
  [[nodiscard]] std::optional<double> voxel_distance(const VoxelKey& key) const;
  // Trilinear interpolation of the voxel distances around the point (0 where not held).
  [[nodiscard]] double distance(const Eigen::Vector3d& point) const;
  // Central differences of voxel distances at the voxel holding the point (metres/metre).
  [[nodiscard]] Eigen::Vector3d gradient(const Eigen::Vector3d& point) const;

  [[nodiscard]] std::size_t block_count() const { return coords_.size(); }
  [[nodiscard]] std::size_t memory_bytes() const;
  // Block b's coordinates (voxel / 8) and its 512 values, x fastest.
  [[nodiscard]] const VoxelKey& block_coords(std::size_t b) const { return coords_[b]; }
  [[nodiscard]] std::span<const std::uint16_t, 512> block_values(std::size_t b) const {
    return std::span<const std::uint16_t, 512>(values_[b]);
  }
  // Adds or replaces a block (file loading).
  void set_block(const VoxelKey& block_coords, std::span<const std::uint16_t, 512> values);

 private:
  using BlockValues = std::array<std::uint16_t, 512>;
  // Squared distances after the separable pass along x, and after the passes along x and y.
  struct BlockPasses {
    BlockValues x, xy;
  };
  struct Box {
    VoxelKey lo, hi;  // inclusive
  };
  struct SiteChange {
    VoxelKey key;
    bool site = false;  // obstacle after the change
  };
  class LineCache;
  class LinePass;
  [[nodiscard]] std::int32_t find(const VoxelKey& block) const;
  std::int32_t allocate(const VoxelKey& block);
  void compute(const occupancy::OccupancyMap& map, const Box& out);
  // False (nothing done) when the domain is too large for the packed line order.
  bool update_lines(std::span<const SiteChange> moved, DistanceFieldUpdate& stats);
  // Redoes one separable pass (axis 0, 1, 2) on the lines through the voxels whose input
  // changed, keys packed in the pass's order (for the x pass: the voxels whose obstacle
  // status changed, flagged when they are obstacles now); returns the voxels whose output
  // changed, packed in the next pass's order.
  std::vector<std::uint64_t> redo_pass(int axis, std::span<const std::uint64_t> keys,
                                       DistanceFieldUpdate& stats);
  [[nodiscard]] std::uint16_t* pass_values(int axis, std::int32_t block);
  void compute_tiled(const occupancy::OccupancyMap& map, const Box& out, bool parallel_tiles);
  [[nodiscard]] bool stores(const occupancy::OccupancyMap& map,
                            const occupancy::BlockData& b) const;
  [[nodiscard]] bool is_site(const occupancy::LogOddsModel& model, float log_odds) const;

  DistanceFieldConfig config_;
  double resolution_ = 0.05;
  std::int32_t cap_cells_ = 40;
  std::optional<Box> domain_;  // free voxels (or known ones), grown by updates
  std::vector<BlockValues> values_;
  bool keeps_passes_ = false;  // passes_ is held (and exact) for every block
  std::vector<BlockPasses> passes_;
  std::vector<VoxelKey> coords_;
  std::unordered_map<std::uint64_t, std::int32_t> index_;
};

}  // namespace minemap::feasible
