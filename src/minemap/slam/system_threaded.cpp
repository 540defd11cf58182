// SlamSystem's threaded mode: tracking on the caller's thread against the latest map
// snapshot, local mapping on the MappingStage's thread.

#include "minemap/slam/system.hpp"

#include "minemap/slam/map_file.hpp"

namespace minemap::slam {

void SlamSystem::track_threaded(Frame frame, FrameReport& report, const FrameRebuilder& rebuild) {
  if (awaiting_keyframe_ && config_.mapping_stage.wait_for_insertion) {
    install(stage_->wait_snapshot(jobs_pushed_), report);
    report.waited_for_mapping = true;
  } else if (std::unique_ptr<MapSnapshot> snapshot = stage_->take_snapshot()) {
    install(std::move(snapshot), report);
  }
  if (map_.keyframes().empty()) {
    report.state = TrackingState::kNotInitialized;
    if (!can_initialize(report)) return;
    // The first keyframe is mapped before anything can be tracked against it.
    push_keyframe(std::move(frame), Rigid3d(), {}, true);
    install(stage_->wait_snapshot(jobs_pushed_), report);
    report.state = TrackingState::kTracked;
    report.inliers = static_cast<int>(map_.points().size());
    return;
  }
  // Tracking may fail only because the keyframe that would carry it on is still being
  // mapped: then it waits for that keyframe's points and tries the frame again.
  std::optional<Tracker> before;
  if (awaiting_keyframe_) before = tracker_;
  TrackingResult tracked = tracker_.track(frame, map_, &index_, rebuild);
  if (tracked.state == TrackingState::kLost && before) {
    tracker_ = std::move(*before);
    install(stage_->wait_snapshot(jobs_pushed_), report);
    tracked = tracker_.track(frame, map_, &index_, rebuild);
    report.waited_for_mapping = true;
  }
  if (!report_tracking(tracked, report)) return;
  if (tracked.rebuilt) frame = std::move(*tracked.rebuilt);
  if (tracked.needs_keyframe) {
    if (config_.mapping_stage.wait_for_idle) {
      if (std::unique_ptr<MapSnapshot> snapshot = stage_->wait_idle()) {
        install(std::move(snapshot), report);
      }
    }
    if (stage_->accepts_keyframe()) {
      push_keyframe(std::move(frame), tracked.camera_from_world, tracked.matches, false);
      return;
    }
    report.keyframe_declined = true;
  }
  const KeyFrameId reference = tracked.reference_keyframe;
  poses_.push_back(
      {report.timestamp_s, reference,
       map_.world_from_keyframe(reference)->inverse() * tracked.camera_from_world.inverse()});
}

void SlamSystem::push_keyframe(Frame frame, const Rigid3d& camera_from_world,
                               const std::vector<MapPointId>& matches, bool initial) {
  // The frame's pose is the keyframe's; which keyframe is known once it is mapped.
  unmapped_keyframe_poses_[frame.index] = poses_.size();
  poses_.push_back({frame.timestamp_s, kNoId, Rigid3d()});
  awaiting_keyframe_ = true;
  jobs_pushed_ =
      stage_->push({std::move(frame), camera_from_world, matches, initial, counter_changes()});
}

std::vector<CounterDelta> SlamSystem::counter_changes() {
  std::vector<CounterDelta> changes = std::move(pending_counters_);
  pending_counters_.clear();
  std::size_t i = 0;
  for (const auto& [id, point] : map_.points()) {
    auto& [visible, found] = counters_at_install_[i++];
    if (point.visible != visible || point.found != found) {
      changes.push_back({id, point.visible - visible, point.found - found});
    }
    visible = point.visible;
    found = point.found;
  }
  return changes;
}

void SlamSystem::install(std::unique_ptr<MapSnapshot> snapshot, FrameReport& current) {
  pending_counters_ = counter_changes();  // made on the copy being replaced
  if (snapshot->keyframes_inserted == jobs_pushed_) awaiting_keyframe_ = false;
  // A loop closure moved the map: the last tracked frame keeps its pose relative to its
  // reference keyframe, which moved from its pose in the copy being replaced.
  std::optional<Rigid3d> reference_before;
  if (!snapshot->closures.empty()) {
    reference_before = map_.world_from_keyframe(tracker_.reference_keyframe());
    current.loop_closed = true;
    for (LoopClosure& c : snapshot->closures) closures_.push_back(std::move(c));
  }
  map_ = std::move(snapshot->map);
  if (reference_before) {
    if (const auto after = map_.world_from_keyframe(tracker_.reference_keyframe())) {
      tracker_.move_last_frame(*reference_before * after->inverse());
    }
  }
  index_ = std::move(snapshot->index);
  counters_at_install_.clear();
  for (const auto& [id, point] : map_.points()) {
    counters_at_install_.push_back({point.visible, point.found});
  }
  // The newest keyframe becomes tracking's reference, if mapping has not culled it already.
  if (!snapshot->records.empty() && map_.has_keyframe(snapshot->records.back().keyframe)) {
    tracker_.keyframe_inserted(map_, snapshot->records.back().keyframe);
  }
  apply_records(std::move(snapshot->records), &current);
}

void SlamSystem::apply_records(std::vector<KeyframeRecord> records, FrameReport* current) {
  for (const KeyframeRecord& r : records) {
    FrameReport* report = r.frame_index < reports_.size() ? &reports_[r.frame_index] : current;
    if (report != nullptr) {
      report->new_keyframe = r.keyframe;
      report->times.local_mapping_ms = r.mapping_ms;
    }
    if (const auto it = unmapped_keyframe_poses_.find(r.frame_index);
        it != unmapped_keyframe_poses_.end()) {
      poses_[it->second].reference = r.keyframe;
      unmapped_keyframe_poses_.erase(it);
    }
  }
  records_.insert(records_.end(), records.begin(), records.end());
}

void SlamSystem::finish() {
  if (stage_) take_back_stage();
}

void SlamSystem::start_stage() {
  stage_ = std::make_unique<MappingStage>(map_, mapper_, index_, closer_, config_.mapping_stage);
  counters_at_install_.clear();
  for (const auto& [id, point] : map_.points()) {
    counters_at_install_.push_back({point.visible, point.found});
  }
  pending_counters_.clear();
}

void SlamSystem::take_back_stage() {
  // Tracking's visible/found counts on the copy it holds, not sent with a keyframe yet.
  const std::vector<CounterDelta> counters = counter_changes();
  MappingStage::Final final = stage_->finish();
  stage_.reset();
  map_ = std::move(final.map);
  for (const CounterDelta& c : counters) {
    if (!map_.has_point(c.point)) continue;
    if (c.visible != 0) map_.count_visible(c.point, c.visible);
    if (c.found != 0) map_.count_found(c.point, c.found);
  }
  index_ = std::move(final.index);
  mapper_.restore(std::move(final.mapper));
  closer_.restore(std::move(final.loops));
  // The newest keyframe becomes tracking's reference, as an installed snapshot makes it.
  const KeyFrameId newest = final.records.empty() ? kNoId : final.records.back().keyframe;
  if (newest != kNoId && map_.has_keyframe(newest)) tracker_.keyframe_inserted(map_, newest);
  // The snapshots' records of this stage, replaced by its complete ones.
  records_.resize(records_settled_);
  apply_records(std::move(final.records), nullptr);
  records_settled_ = records_.size();
  closures_.resize(closures_settled_);
  for (LoopClosure& c : final.closures) closures_.push_back(std::move(c));
  closures_settled_ = closures_.size();
  sent_before_ += jobs_pushed_;
  jobs_pushed_ = 0;
  awaiting_keyframe_ = false;
}

SlamState SlamSystem::checkpoint() {
  if (!stage_) return collect_state();
  take_back_stage();
  SlamState state = collect_state();
  start_stage();
  return state;
}

}  // namespace minemap::slam
