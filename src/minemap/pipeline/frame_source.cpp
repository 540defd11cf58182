#include "minemap/pipeline/frame_source.hpp"

#include <chrono>

namespace minemap::pipeline {

FrameSource::FrameSource(const io::RgbdRecording& dataset, FrameSourceConfig config,
                         std::vector<depth::FilterStage> filters)
    : dataset_(dataset),
      config_(config),
      filters_(filters),
      filter_(!filters.empty()),
      frames_(config.max_frames > 0 ? std::min(config.max_frames, dataset.size()) : dataset.size()),
      start_(Clock::now()),
      loader_([this] { load_all(); }) {}

FrameSource::~FrameSource() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  loader_.join();
}

FrameSource::Clock::time_point FrameSource::due(std::size_t i) const {
  return start_ + std::chrono::duration_cast<Clock::duration>(
                      std::chrono::duration<double>(dataset_.timestamp(i) - dataset_.timestamp(0)));
}

void FrameSource::load_all() {
  try {
    for (std::size_t i = 0; i < frames_; ++i) {
      if (config_.realtime) {
        // A camera does not wait: a frame whose successor is already due is gone.
        if (i + 1 < frames_ && Clock::now() >= due(i + 1)) {
          std::lock_guard lock(mutex_);
          ++dropped_;
          continue;
        }
        std::this_thread::sleep_until(due(i));
      }
      const Clock::time_point released = config_.realtime ? due(i) : Clock::now();
      SourcedFrame item{i, dataset_.load(i), {}, 0.0, 0.0};
      const auto filter_start = Clock::now();
      // The chain hands out a new buffer while the previous result is still held. It runs in
      // the loader's own one-thread arena, so that its parallel loops neither wait for nor run
      // the tracking thread's tasks.
      item.filtered_depth = filter_
                                ? arena_.execute([&] { return filters_.apply(item.frame.depth_m); })
                                : item.frame.depth_m;
      item.filter_ms =
          std::chrono::duration<double, std::milli>(Clock::now() - filter_start).count();
      std::unique_lock lock(mutex_);
      if (config_.realtime) {
        if (queue_.size() >= config_.capacity) {  // the run is behind: the oldest goes
          queue_.pop_front();
          ++dropped_;
        }
      } else {
        changed_.wait(lock, [&] { return stop_ || queue_.size() < config_.capacity; });
      }
      if (stop_) return;
      queue_.emplace_back(std::move(item), released);
      changed_.notify_all();
    }
  } catch (...) {
    std::lock_guard lock(mutex_);
    error_ = std::current_exception();
  }
  std::lock_guard lock(mutex_);
  done_ = true;
  changed_.notify_all();
}

std::optional<SourcedFrame> FrameSource::next() {
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return !queue_.empty() || done_; });
  if (queue_.empty()) {
    if (error_) std::rethrow_exception(error_);
    return std::nullopt;
  }
  auto [item, due] = std::move(queue_.front());
  queue_.pop_front();
  changed_.notify_all();
  if (config_.realtime) {
    item.late_ms = std::chrono::duration<double, std::milli>(Clock::now() - due).count();
  }
  return std::move(item);
}

std::size_t FrameSource::dropped() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

}  // namespace minemap::pipeline
