#include "minemap/slam/system.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "minemap/core/error.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/slam/dust_filter.hpp"

namespace minemap::slam {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

MapStoreConfig map_config(const OrbConfig& orb) {
  MapStoreConfig config;
  config.scale_factor = orb.scale_factor;
  config.levels = orb.levels;
  return config;
}

}  // namespace

namespace {

double upper_median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

double max_of(const std::vector<double>& values) {
  return values.empty() ? 0.0 : *std::max_element(values.begin(), values.end());
}

}  // namespace

MappingStageSummary summarize_mapping_stage(const SlamSystem& system) {
  MappingStageSummary s;
  std::vector<double> wait, insert, mapping, snapshot;
  for (const KeyframeRecord& r : system.mapping_records()) {
    wait.push_back(r.wait_ms);
    insert.push_back(r.insert_ms);
    mapping.push_back(r.mapping_ms);
    snapshot.push_back(r.snapshot_ms);
    s.keyframes_not_refined += r.refined ? 0 : 1;
    s.adjustments_stopped_early += r.adjustment_stopped ? 1 : 0;
    s.max_queue_length = std::max(s.max_queue_length, r.queue_length);
  }
  for (const FrameReport& r : system.reports()) {
    s.keyframes_declined += r.keyframe_declined ? 1 : 0;
    s.frames_waited_for_mapping += r.waited_for_mapping ? 1 : 0;
  }
  s.keyframes_mapped = mapping.size();
  s.median_wait_ms = upper_median(wait);
  s.max_wait_ms = max_of(wait);
  s.median_new_points_ready_ms = upper_median(insert);
  s.max_new_points_ready_ms = max_of(insert);
  s.median_mapping_ms = upper_median(mapping);
  s.max_mapping_ms = max_of(mapping);
  s.median_snapshot_ms = upper_median(snapshot);
  return s;
}

SlamConfig tum_freiburg1_config(SlamConfig config) {
  config.rgbd.stereo_weight = kTumStereoWeight;
  config.rolling_shutter_readout_s = io::tum_freiburg1_rig().color_readout_s;
  return config;
}

SlamSystem::SlamSystem(const PinholeCamera& camera, SlamConfig config)
    : camera_(camera),
      config_(config),
      extractor_(config.orb),
      rgbd_(RgbdCamera::create(camera, config.rgbd, extractor_.level_scales())),
      map_(map_config(config.orb)),
      tracker_(config.tracking, rgbd_),
      mapper_(config.local_mapping, rgbd_),
      index_(config.index),
      closer_(config.loop_closing, rgbd_) {
  camera_.validate();
  if (config_.threaded) start_stage();
}

SlamSystem::~SlamSystem() = default;  // the mapping stage, if any, stops and joins

ExposureTiming SlamSystem::exposure_timing(const io::RgbdFrame& input) const {
  ExposureTiming timing;
  const std::optional<Tracker::Motion> motion = tracker_.motion();
  if (!motion || input.timestamp_s <= motion->last_timestamp_s) return timing;
  const double interval_s = input.timestamp_s - motion->last_timestamp_s;
  const Eigen::Quaterniond turn = motion->current_from_last.rotation();
  if (config_.compensate_depth_delay) {
    // The rotation over the depth-to-colour delay, a fraction of the last frame-to-frame one.
    const double fraction = (input.depth_timestamp_s - input.timestamp_s) / interval_s;
    timing.depth_from_color = Eigen::Quaterniond::Identity().slerp(fraction, turn);
  }
  if (config_.rolling_shutter_readout_s > 0.0) {
    timing.turn_per_interval = turn;
    timing.readout_fraction = config_.rolling_shutter_readout_s / interval_s;
  }
  return timing;
}

FrameReport SlamSystem::process(const io::RgbdFrame& input) {
  const auto start = Clock::now();
  const double timestamp_s = input.timestamp_s;
  if (resumed_after_s_) resume(timestamp_s);
  const cv::Mat& bgr = input.rgb;
  if (bgr.cols != camera_.width || bgr.rows != camera_.height) {
    throw InputError("frame at " + std::to_string(timestamp_s) + " s is " +
                     std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                     ", the camera is " + std::to_string(camera_.width) + "x" +
                     std::to_string(camera_.height));
  }
  FrameReport report;
  report.index = reports_.size();
  report.timestamp_s = timestamp_s;
  cv::Mat gray;
  if (bgr.channels() == 3) {
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = bgr.clone();
  }
  cv::Mat depth = input.depth_m;
  if (config_.rgbd.dust_filter.enabled && !depth.empty()) {
    depth = depth.clone();
    report.dust_specks = remove_dust_specks(gray, depth, config_.rgbd.dust_filter);
  }
  if (config_.clahe_below_mean > 0.0 && cv::mean(gray)[0] < config_.clahe_below_mean) {
    cv::Mat normalized;
    cv::createCLAHE(config_.clahe_clip_limit, cv::Size(config_.clahe_tiles, config_.clahe_tiles))
        ->apply(gray, normalized);
    gray = normalized;
    report.contrast_normalized = true;
  }
  const OrbFeatures orb = extractor_.extract(gray);
  const ExposureTiming timing = exposure_timing(input);
  FrameRebuilder rebuild;
  if (timing.readout_fraction > 0.0) {
    // Tracking redoes the rolling-shutter correction with the turn it measures. It calls this
    // only within this process() call, so the features and depth are borrowed, not copied.
    rebuild = [this, &orb, &depth, timing, index = report.index,
               timestamp_s](const Eigen::Quaterniond& turn) {
      ExposureTiming measured = timing;
      measured.turn_per_interval = turn;
      return make_frame(index, timestamp_s, orb, depth, camera_, rgbd_, measured,
                        config_.rgbd.stereo_weight);
    };
  }
  Frame frame = make_frame(report.index, timestamp_s, orb, depth, camera_, rgbd_, timing,
                           config_.rgbd.stereo_weight);
  report.times.extraction_ms = ms_since(start);
  report.features = static_cast<int>(frame.size());
  report.rejected_on_dust = frame.rejected_on_dust;
  for (const Feature& f : frame.features) report.features_with_depth += f.has_depth() ? 1 : 0;

  if (stage_) {
    track_threaded(std::move(frame), report, rebuild);
  } else if (map_.keyframes().empty()) {
    initialize(std::move(frame), report);
  } else {
    track(std::move(frame), report, rebuild);
  }
  report.total_ms = ms_since(start);
  reports_.push_back(report);
  return report;
}

bool SlamSystem::report_tracking(const TrackingResult& tracked, FrameReport& report) {
  report.state = tracked.state;
  report.inliers = tracked.inliers;
  report.relocalizations_refused = tracked.relocalizations_refused;
  report.refused_distance_m = tracked.refused_distance_m;
  if (tracked.relocalizations_refused > 0) {
    spdlog::warn(
        "slam: frame {} ({:.3f} s): relocalization refused, {:.1f} m from the last tracked pose "
        "(farther than the camera can have moved)",
        report.index, report.timestamp_s, tracked.refused_distance_m);
  }
  report.times.frame_to_frame_ms = tracked.times.frame_to_frame_ms;
  report.times.relocalization_ms = tracked.times.relocalization_ms;
  report.times.local_map_ms = tracked.times.local_map_ms;
  return tracked.state == TrackingState::kTracked || tracked.state == TrackingState::kRelocalized;
}

void SlamSystem::track(Frame frame, FrameReport& report, const FrameRebuilder& rebuild) {
  if (config_.localize_only) {
    localize(frame, report, rebuild);
    return;
  }
  TrackingResult tracked = tracker_.track(frame, map_, &index_, rebuild);
  if (!report_tracking(tracked, report)) return;
  if (tracked.rebuilt) frame = std::move(*tracked.rebuilt);
  KeyFrameId reference = tracked.reference_keyframe;
  if (tracked.needs_keyframe) {
    const auto mapping_start = Clock::now();
    const LocalMappingStats stats =
        mapper_.process(map_, std::move(frame), tracked.camera_from_world, tracked.matches, false);
    index_.update(map_);
    if (std::optional<LoopClosure> closure = closer_.process(map_, index_, stats.keyframe)) {
      closures_.push_back(std::move(*closure));
      report.loop_closed = true;
    }
    tracker_.keyframe_inserted(map_, stats.keyframe);
    report.new_keyframe = reference = stats.keyframe;
    report.times.local_mapping_ms = ms_since(mapping_start);
  }
  // A keyframe's own frame is the keyframe: bundle adjustment may have moved it since.
  const Rigid3d keyframe_from_camera =
      report.new_keyframe != kNoId
          ? Rigid3d()
          : map_.world_from_keyframe(reference)->inverse() * tracked.camera_from_world.inverse();
  poses_.push_back({report.timestamp_s, reference, keyframe_from_camera});
}

bool SlamSystem::can_initialize(const FrameReport& report) const {
  return report.features > config_.min_initial_features &&
         report.features_with_depth >= config_.min_initial_depth_features;
}

void SlamSystem::initialize(Frame frame, FrameReport& report) {
  report.state = TrackingState::kNotInitialized;
  if (config_.localize_only || !can_initialize(report)) return;
  const auto start = Clock::now();
  const double timestamp_s = frame.timestamp_s;
  const LocalMappingStats stats = mapper_.process(map_, std::move(frame), Rigid3d(), {}, true);
  index_.update(map_);
  tracker_.keyframe_inserted(map_, stats.keyframe);
  report.state = TrackingState::kTracked;
  report.new_keyframe = stats.keyframe;
  report.inliers = stats.new_points;
  report.times.local_mapping_ms = ms_since(start);
  poses_.push_back({timestamp_s, stats.keyframe, Rigid3d()});
}

Trajectory SlamSystem::trajectory() const {
  Trajectory trajectory;
  for (const FramePose& pose : poses_) {
    if (pose.reference == kNoId) continue;  // threaded: its keyframe is not mapped yet
    trajectory.push_back(
        {pose.timestamp_s, *map_.world_from_keyframe(pose.reference) * pose.keyframe_from_camera});
  }
  return trajectory;
}

Trajectory SlamSystem::keyframe_trajectory() const {
  Trajectory trajectory;
  for (const auto& [id, kf] : map_.keyframes()) {
    trajectory.push_back({kf.frame.timestamp_s, kf.camera_from_world.inverse()});
  }
  return trajectory;
}

PointCloud SlamSystem::sparse_map() const {
  PointCloud cloud;
  for (const auto& [id, point] : map_.points())
    cloud.points.push_back(point.position_world.cast<float>());
  return cloud;
}

}  // namespace minemap::slam
