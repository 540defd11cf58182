#include "minemap/slam/mapping_stage.hpp"

#include <stdexcept>

namespace minemap::slam {

namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

MappingStage::MappingStage(MapStore map, LocalMapper mapper, KeyframeIndex index, LoopCloser closer,
                           MappingStageConfig config)
    : config_(config),
      map_(std::move(map)),
      mapper_(std::move(mapper)),
      index_(std::move(index)),
      closer_(std::move(closer)),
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
  return !closing_ && queue_.size() < config_.max_queued_keyframes;
}

void MappingStage::set_closing(bool closing) {
  {
    const std::lock_guard lock(mutex_);
    closing_ = closing;
  }
  done_.notify_all();
}

bool MappingStage::job_waiting() const {
  const std::lock_guard lock(mutex_);
  return !queue_.empty() || stop_;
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
  done_.wait(lock, [&] { return error_ || (inserted_ >= jobs && published_); });
  rethrow_locked();
  return std::move(published_);
}

std::unique_ptr<MapSnapshot> MappingStage::wait_idle() {
  std::unique_lock lock(mutex_);
  // A loop correction is not waited for: tracking declines its keyframe instead.
  done_.wait(lock, [&] { return error_ || closing_ || (queue_.empty() && !busy_); });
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
  // The thread has ended: its state is ours now.
  return {std::move(map_),      std::move(index_), std::move(history_),
          std::move(closures_), mapper_.state(),   closer_.state()};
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
      process(std::move(job));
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

double MappingStage::publish(const KeyframeRecord* delivered, bool job_done) {
  const auto start = Clock::now();
  auto snapshot = std::make_unique<MapSnapshot>(MapSnapshot{0, map_, index_, {}, {}});
  const double ms = ms_between(start, Clock::now());
  {
    const std::lock_guard lock(mutex_);
    if (delivered != nullptr) ++inserted_;
    if (job_done) busy_ = false;
    snapshot->keyframes_inserted = inserted_;
    // A snapshot not taken yet is replaced; its records carry over.
    if (published_) {
      snapshot->records = std::move(published_->records);
      snapshot->closures = std::move(published_->closures);
    }
    if (delivered != nullptr) snapshot->records.push_back(*delivered);
    for (LoopClosure& c : unpublished_closures_) snapshot->closures.push_back(std::move(c));
    unpublished_closures_.clear();
    published_ = std::move(snapshot);
  }
  done_.notify_all();
  return ms;
}

void MappingStage::process(QueuedJob queued) {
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
  LocalMappingStats stats =
      mapper_.insert(map_, std::move(job.frame), job.camera_from_world, job.matches, job.initial);
  index_.update(map_);
  record.keyframe = stats.keyframe;
  // Tracking can have the keyframe and its new points now; the rest can wait.
  record.insert_ms = ms_between(queued.queued, Clock::now());
  record.snapshot_ms = publish(&record, false);
  record.refined = !job_waiting();
  if (record.refined) {
    // A keyframe arriving meanwhile ends the bundle adjustment early, as in ORB-SLAM.
    mapper_.refine(map_, stats, [this] { return job_waiting(); });
    record.adjustment_stopped = stats.bundle_adjustment.stopped;
    index_.update(map_);
    if (std::optional<LoopVerification> loop = closer_.detect_loop(map_, index_, stats.keyframe)) {
      // Tracking goes on without new keyframes meanwhile, as in ORB-SLAM.
      set_closing(true);
      LoopClosure closure = closer_.correct(map_, stats.keyframe, *loop);
      closure.detection_ms = closer_.last_detection().ms;
      set_closing(false);
      record.loop_closed = true;
      closures_.push_back(closure);
      unpublished_closures_.push_back(std::move(closure));
    }
  }
  record.mapping_ms = ms_between(start, Clock::now()) - record.snapshot_ms;
  record.snapshot_ms += publish(nullptr, true);
  history_.push_back(record);
}

}  // namespace minemap::slam
