#include "minemap/slam/mapping_stage.hpp"

#include <stdexcept>

namespace minemap::slam {

namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

MappingStage::MappingStage(MapStore map, LocalMapper mapper, KeyframeIndex index,
                           MappingStageConfig config)
    : config_(config),
      map_(std::move(map)),
      mapper_(std::move(mapper)),
      index_(std::move(index)),
      thread_([this] { run(); }) {}

MappingStage::~MappingStage() {
  {
    const std::lock_guard lock(mutex_);
    stop_ = true;
  }
  work_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void MappingStage::rethrow_locked() const {
  if (error_) std::rethrow_exception(error_);
}

bool MappingStage::accepts_keyframe() const {
  const std::lock_guard lock(mutex_);
  return pushed_ - processed_ < config_.max_keyframes_in_flight;
}

std::uint64_t MappingStage::push(KeyframeJob job) {
  std::uint64_t pushed = 0;
  {
    const std::lock_guard lock(mutex_);
    rethrow_locked();
    if (stop_) throw std::logic_error("mapping stage: keyframe pushed after finish");
    queue_.push_back({std::move(job), Clock::now(), queue_.size()});
    pushed = ++pushed_;
  }
  work_.notify_one();
  return pushed;
}

std::unique_ptr<MapSnapshot> MappingStage::take_snapshot() {
  const std::lock_guard lock(mutex_);
  rethrow_locked();
  return std::move(published_);
}

std::unique_ptr<MapSnapshot> MappingStage::wait_snapshot(std::uint64_t jobs) {
  std::unique_lock lock(mutex_);
  done_.wait(lock, [&] { return error_ || (processed_ >= jobs && published_); });
  rethrow_locked();
  return std::move(published_);
}

MappingStage::Final MappingStage::finish() {
  {
    std::unique_lock lock(mutex_);
    done_.wait(lock, [&] { return error_ || (queue_.empty() && !busy_); });
    rethrow_locked();
    stop_ = true;
  }
  work_.notify_all();
  thread_.join();
  // The thread has ended: its state is ours now. Records of a snapshot never taken are
  // still owed to the caller.
  std::vector<KeyframeRecord> records;
  if (published_) records = std::move(published_->records);
  records.insert(records.end(), records_.begin(), records_.end());
  return {std::move(map_), std::move(index_), std::move(records)};
}

void MappingStage::run() {
  while (true) {
    QueuedJob job;
    {
      std::unique_lock lock(mutex_);
      work_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      job = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    try {
      const KeyframeRecord record = process(std::move(job));
      records_.push_back(record);
      const auto copy_start = Clock::now();
      auto snapshot = std::make_unique<MapSnapshot>(MapSnapshot{0, map_, index_, {}});
      records_.back().snapshot_ms = ms_between(copy_start, Clock::now());
      {
        const std::lock_guard lock(mutex_);
        snapshot->keyframes_done = ++processed_;
        // A snapshot not taken yet is replaced; its records carry over.
        if (published_) {
          snapshot->records = std::move(published_->records);
        }
        snapshot->records.insert(snapshot->records.end(), records_.begin(), records_.end());
        records_.clear();
        published_ = std::move(snapshot);
        busy_ = false;
      }
    } catch (...) {
      const std::lock_guard lock(mutex_);
      error_ = std::current_exception();
      busy_ = false;
      stop_ = true;
    }
    done_.notify_all();
    if (error_ != nullptr) return;
  }
}

KeyframeRecord MappingStage::process(QueuedJob queued) {
  const auto start = Clock::now();
  KeyframeJob& job = queued.job;
  KeyframeRecord record;
  record.frame_index = job.frame.index;
  record.wait_ms = ms_between(queued.queued, start);
  record.queue_length = queued.queue_length;
  for (const CounterDelta& c : job.counters) {
    if (!map_.has_point(c.point)) continue;
    if (c.visible > 0) map_.count_visible(c.point, c.visible);
    if (c.found > 0) map_.count_found(c.point, c.found);
  }
  const LocalMappingStats stats =
      mapper_.process(map_, std::move(job.frame), job.camera_from_world, job.matches, job.initial);
  index_.update(map_);
  record.keyframe = stats.keyframe;
  record.mapping_ms = ms_between(start, Clock::now());
  return record;
}

}  // namespace minemap::slam
