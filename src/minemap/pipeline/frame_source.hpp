#pragma once
// Frames of a recording delivered to the run by a loader thread through a bounded queue. The
// loader also runs the depth filters (in frame order, every frame, as the temporal filter
// needs), so that filtering overlaps with tracking. Live, a frame whose successor is already
// due when the loader gets to it is dropped, as a camera delivers at its rate whether or not
// anyone keeps up (the depth filters then see only the frames the run gets).
// Offline, every frame arrives (the loader waits for room). Live (realtime), each frame is
// released at its time stamp as a camera would deliver it, and when the run has fallen
// behind, the oldest waiting frame is dropped, as a camera driver's queue does.

#include <tbb/task_arena.h>

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>

#include "minemap/depth/filters.hpp"
#include "minemap/io/rgbd_recording.hpp"

namespace minemap::pipeline {

struct FrameSourceConfig {
  bool realtime = false;
  std::size_t capacity = 3;    // frames waiting at most
  std::size_t max_frames = 0;  // 0: all
};

struct SourcedFrame {
  std::size_t index = 0;   // in the recording
  io::RgbdFrame frame;     // as recorded
  cv::Mat filtered_depth;  // CV_32FC1 metres, through the filters
  double filter_ms = 0.0;
  double late_ms = 0.0;  // realtime: how long after its due time the run took it
};

class FrameSource {
 public:
  FrameSource(const io::RgbdRecording& dataset, FrameSourceConfig config,
              std::vector<depth::FilterStage> filters);
  ~FrameSource();
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  // The next frame; nullopt at the end. Rethrows what the loader threw (a bad image).
  std::optional<SourcedFrame> next();
  [[nodiscard]] std::size_t frames() const { return frames_; }
  [[nodiscard]] std::size_t dropped() const;

 private:
  using Clock = std::chrono::steady_clock;
  void load_all();
  [[nodiscard]] Clock::time_point due(std::size_t frame) const;  // realtime release time

  const io::RgbdRecording& dataset_;
  FrameSourceConfig config_;
  depth::DepthFilterChain filters_;  // used by the loader thread only
  tbb::task_arena arena_{1};         // the loader's, for the filters
  bool filter_ = false;
  std::size_t frames_ = 0;
  Clock::time_point start_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<std::pair<SourcedFrame, Clock::time_point>> queue_;
  bool done_ = false, stop_ = false;
  std::size_t dropped_ = 0;
  std::exception_ptr error_;
  std::thread loader_;  // last: starts once everything above exists
};

}  // namespace minemap::pipeline
