#pragma once
// A stereo recording to filtered depth, frame after frame, with several frames in flight so
// that both cores stay busy: rectification, matching and the filters before the first
// temporal stage run for several frames at once, the temporal stages strictly in frame order,
// so every result equals the one-frame-at-a-time pipeline's (StereoDepth + DepthFilterChain).

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "minemap/depth/filters.hpp"
#include "minemap/depth/stereo_depth.hpp"

namespace minemap::depth {

struct DepthStreamConfig {
  StereoDepthConfig stereo;
  std::vector<FilterStage> filters = default_chain();
  int frames_in_flight = 2;  // 1: one frame at a time (lowest latency)
};

// Raw (unrectified) images of the calibrated size.
struct StereoInput {
  cv::Mat left, right;
};

struct DepthStreamResult {
  std::size_t index = 0;      // frame number from 0, in source order
  StereoDepth::Frame stereo;  // rectified left image, raw disparity and depth
  cv::Mat filtered_m;         // CV_32FC1 depth after the filter chain, 0 = invalid
};

class DepthStream {
 public:
  // Throws InputError when the pair cannot be rectified or a filter's config is invalid.
  DepthStream(const io::StereoPair& pair, DepthStreamConfig config);

  using Source = std::function<std::optional<StereoInput>()>;  // nullopt: no more frames
  using Sink = std::function<void(DepthStreamResult)>;
  // Pulls frames from source until it returns nullopt and hands each result to sink in frame
  // order. source and sink are each called by one thread at a time; exceptions propagate.
  void run(const Source& source, const Sink& sink);

  [[nodiscard]] const PinholeCamera& depth_camera() const;
  [[nodiscard]] double baseline_m() const;

 private:
  // What one frame in flight uses: its own matcher (SGBM keeps work buffers) and filters.
  struct Slot {
    StereoDepth stereo;
    DepthFilterChain before_temporal, after_temporal;
  };
  DepthStreamConfig config_;
  std::vector<std::unique_ptr<Slot>> slots_;
  DepthFilterChain temporal_;  // the stages from the first to the last temporal one, in order
};

}  // namespace minemap::depth
