#pragma once
// The occupancy map's parameters (defaults as OctoMap's) and its log-odds arithmetic.

#include <cmath>
#include <limits>

namespace minemap::occupancy {

struct OccupancyConfig {
  double resolution_m = 0.05;  // edge of the finest voxel (the seed's 0.05 m)
  double prob_hit = 0.7;       // OctoMap's default hit probability
  double prob_miss = 0.4;      // OctoMap's default miss probability
  double clamp_min = 0.1192;   // OctoMap's clamping thresholds
  double clamp_max = 0.971;
  // Seed section 3.4: p >= occupied_threshold is occupied, p < free_threshold is free,
  // in between is unknown. Both at OctoMap's occupancy threshold 0.5 by default, which
  // makes the classification OctoMap's isNodeOccupied().
  double free_threshold = 0.5;
  double occupied_threshold = 0.5;
  // A ray longer than this only carves free space up to this range (<= 0: unlimited).
  double max_range_m = 5.0;
  // Record voxels whose state changed, for take_changes() (off: the record grows until taken).
  bool track_changes = false;

  // Throws InputError naming the first bad field.
  void validate() const;
};

enum class VoxelState { kUnknown, kFree, kOccupied };

[[nodiscard]] const char* to_string(VoxelState state);

// log(p / (1 - p)) computed in double and stored as float, as OctoMap does.
[[nodiscard]] inline float log_odds(double probability) {
  return static_cast<float>(std::log(probability / (1.0 - probability)));
}
[[nodiscard]] inline double probability(float log_odds_value) {
  return 1.0 - 1.0 / (1.0 + std::exp(static_cast<double>(log_odds_value)));
}

// A voxel never observed. Finite log-odds are always inside [clamp_min, clamp_max].
inline constexpr float kUnknownLogOdds = -std::numeric_limits<float>::infinity();
[[nodiscard]] inline bool is_known(float log_odds_value) {
  return log_odds_value != kUnknownLogOdds;
}

// The config in log-odds form, used by every kernel.
struct LogOddsModel {
  float hit = 0.0f, miss = 0.0f, min = 0.0f, max = 0.0f, free_below = 0.0f, occupied_from = 0.0f;

  explicit LogOddsModel(const OccupancyConfig& config)
      : hit(log_odds(config.prob_hit)),
        miss(log_odds(config.prob_miss)),
        min(log_odds(config.clamp_min)),
        max(log_odds(config.clamp_max)),
        free_below(log_odds(config.free_threshold)),
        occupied_from(log_odds(config.occupied_threshold)) {}

  // OctoMap's updateNodeLogOdds: add, then clamp; an unknown voxel starts at 0.
  [[nodiscard]] float update(float value, float delta) const {
    float v = (is_known(value) ? value : 0.0f) + delta;
    if (v < min) return min;
    if (v > max) return max;
    return v;
  }
  [[nodiscard]] VoxelState classify(float value) const {
    if (!is_known(value)) return VoxelState::kUnknown;
    if (value >= occupied_from) return VoxelState::kOccupied;
    if (value < free_below) return VoxelState::kFree;
    return VoxelState::kUnknown;
  }
};

}  // namespace minemap::occupancy
