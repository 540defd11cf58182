#pragma once
// Depth-map filters (seed, sec. 3.3.3), each with its config and defaults, composable in a
// chain: median, temporal, spatial edge-preserving hole filling, range threshold, speckle
// removal. Depth is CV_32FC1 metres with 0 = invalid throughout.

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <variant>
#include <vector>

namespace minemap::depth {

// Median of the valid pixels in a 3x3 or 5x5 window, at valid pixels only (salt-and-pepper).
struct MedianConfig {
  int kernel = 5;  // 3 or 5
};

// Multi-frame exponential average (seed eq. 14): a pixel is averaged with its history while
// the two agree within max_relative_step; a missing pixel keeps its last value for
// persistence_frames frames.
struct TemporalConfig {
  float alpha = 0.4f;  // weight of the new frame (RealSense default)
  float max_relative_step = 0.05f;
  int persistence_frames = 3;
};

// Edge-preserving smoothing and hole filling (seed eq. 15): a recursive average along rows and
// columns that does not cross depth steps larger than max_relative_step, then holes up to
// max_hole_px wide filled by interpolating between their two sides when those agree. A row
// hole between a near and a far side is a stereo occlusion shadow: it takes the far depth.
struct SpatialConfig {
  float alpha = 0.5f;  // smoothing weight of the neighbour (0: no smoothing)
  float max_relative_step = 0.03f;
  int iterations = 2;
  int max_hole_px = 8;
  bool fill_occlusions = true;
};

// Keeps depths in [min_m, max_m].
struct RangeConfig {
  float min_m = 0.2f;
  float max_m = 10.0f;
};

// Invalidates connected regions (neighbours within max_relative_step) smaller than max_size_px.
struct SpeckleConfig {
  int max_size_px = 200;
  float max_relative_step = 0.05f;
};

[[nodiscard]] cv::Mat median_filter(const cv::Mat& depth_m, const MedianConfig& config);
[[nodiscard]] cv::Mat spatial_filter(const cv::Mat& depth_m, const SpatialConfig& config);
[[nodiscard]] cv::Mat range_filter(const cv::Mat& depth_m, const RangeConfig& config);
[[nodiscard]] cv::Mat remove_speckles(const cv::Mat& depth_m, const SpeckleConfig& config);

// Holds the history of one sequence.
class TemporalFilter {
 public:
  explicit TemporalFilter(TemporalConfig config);
  [[nodiscard]] cv::Mat apply(const cv::Mat& depth_m);
  void apply_in_place(cv::Mat& depth_m);  // the same, overwriting depth_m with the result
  void reset();

 private:
  TemporalConfig config_;
  cv::Mat smoothed_m_;      // CV_32FC1
  cv::Mat missing_frames_;  // CV_32SC1, frames since the pixel was last observed
};

using FilterStage =
    std::variant<MedianConfig, TemporalConfig, SpatialConfig, RangeConfig, SpeckleConfig>;

[[nodiscard]] std::string stage_name(const FilterStage& stage);

// Buffers a chain reuses from frame to frame, so that a frame allocates nothing.
struct FilterWorkspace {
  cv::Mat work, scratch;  // CV_32FC1: the map being filtered, the median's output
  cv::Mat mask, near_hole, padded, padded_depth, transposed;
  std::vector<int> region_label, region_size;  // speckle removal's union-find
};

// The stages in order; temporal stages keep their history between apply() calls. apply()
// reuses its buffers: the result it returns is only replaced (by a new buffer) when the caller
// still holds it at the next call. One chain per sequence, never shared between threads.
class DepthFilterChain {
 public:
  explicit DepthFilterChain(std::vector<FilterStage> stages);
  [[nodiscard]] cv::Mat apply(const cv::Mat& depth_m);
  [[nodiscard]] const std::vector<FilterStage>& stages() const { return stages_; }

 private:
  std::vector<FilterStage> stages_;
  std::vector<TemporalFilter> temporal_;  // one per temporal stage, in order
  FilterWorkspace ws_;
};

// The seed's stages in the order that suits them: range, median 5 (salt noise), speckle
// removal (outlier patches, on the median-smoothed map), temporal, spatial hole filling.
[[nodiscard]] std::vector<FilterStage> default_chain();

}  // namespace minemap::depth
