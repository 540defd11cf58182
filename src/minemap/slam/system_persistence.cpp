// SlamSystem's map files and localization-only mode: the state saved and restored whole
// (map_file.hpp), and tracking against a map that stays as it was loaded.

#include <stdexcept>

#include "minemap/core/error.hpp"
#include "minemap/slam/map_file.hpp"
#include "minemap/slam/system.hpp"

namespace minemap::slam {

namespace {

SlamSensor sensor_of(const PinholeCamera& camera, const OrbConfig& orb) {
  return {camera, orb.levels, orb.scale_factor};
}

}  // namespace

SlamSystem::SlamSystem(const PinholeCamera& camera, SlamConfig config, SlamState state)
    : SlamSystem(camera, config) {
  restore(std::move(state));
}

std::unique_ptr<SlamSystem> SlamSystem::load(const std::filesystem::path& file,
                                             const PinholeCamera& camera, SlamConfig config) {
  SlamState state = read_slam_file(file);
  check_sensor(state.sensor, sensor_of(camera, config.orb), file);
  return std::make_unique<SlamSystem>(camera, config, std::move(state));
}

void SlamSystem::restore(SlamState state) {
  stage_.reset();  // the threaded mode's empty stage; a new one starts on the restored map
  check_sensor(state.sensor, sensor_of(camera_, config_.orb), "slam map");
  // The grids follow from the features and the camera; the file does not hold them.
  for (auto& [id, kf] : state.map.keyframes) {
    kf.frame.grid = FeatureGrid(rgbd_, kf.frame.features);
  }
  if (state.tracker.last) {
    Frame& last = state.tracker.last->frame;
    last.grid = FeatureGrid(rgbd_, last.features);
  }
  if (state.tracker.last) resumed_after_s_ = state.tracker.last->frame.timestamp_s;
  map_.restore(std::move(state.map));
  index_.restore(std::move(state.index));
  tracker_.restore(std::move(state.tracker));
  mapper_.restore(std::move(state.mapper));
  closer_.restore(std::move(state.loops));
  reports_ = std::move(state.reports);
  poses_ = std::move(state.anchors);
  if (config_.threaded) start_stage();
}

void SlamSystem::resume(double timestamp_s) {
  const double gap_s = timestamp_s - *resumed_after_s_;
  resumed_after_s_.reset();
  if (gap_s > 0.0 && gap_s <= config_.resume_max_gap_s) return;
  const Tracker::State saved = tracker_.state();
  Tracker::State fresh;
  fresh.reference_keyframe = saved.reference_keyframe;
  fresh.last_keyframe_frame = saved.last_keyframe_frame;
  fresh.last_relocalization_frame = saved.last_relocalization_frame;
  tracker_.restore(fresh);
}

SlamState SlamSystem::state() const {
  if (stage_) {
    throw std::logic_error("SlamSystem: the threaded mode saves its state after finish()");
  }
  return collect_state();
}

SlamState SlamSystem::collect_state() const {
  return {sensor_of(camera_, config_.orb),
          map_.state(),
          index_.state(),
          tracker_.state(),
          mapper_.state(),
          closer_.state(),
          reports_,
          poses_};
}

void SlamSystem::save(const std::filesystem::path& file) const { write_slam_file(file, state()); }

void SlamSystem::localize(const Frame& frame, FrameReport& report, const FrameRebuilder& rebuild) {
  // Tracking counts each point's visible and found frames on the map; those counts are put
  // back, so that the map saved afterwards is the one loaded.
  std::vector<std::pair<int, int>> counters;
  counters.reserve(map_.points().size());
  for (const auto& [id, point] : map_.points()) counters.push_back({point.visible, point.found});
  const TrackingResult tracked = tracker_.track(frame, map_, &index_, rebuild);
  auto counter = counters.begin();
  for (const auto& [id, point] : map_.points()) {
    const auto [visible, found] = *counter++;
    if (point.visible != visible) map_.count_visible(id, visible - point.visible);
    if (point.found != found) map_.count_found(id, found - point.found);
  }
  if (!report_tracking(tracked, report)) return;
  const KeyFrameId reference = tracked.reference_keyframe;
  poses_.push_back(
      {report.timestamp_s, reference,
       map_.world_from_keyframe(reference)->inverse() * tracked.camera_from_world.inverse()});
}

}  // namespace minemap::slam
