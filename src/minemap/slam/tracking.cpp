#include "minemap/slam/tracking.hpp"

#include <algorithm>
#include <chrono>
#include <map>
#include <set>

namespace minemap::slam {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

int count_matches(const std::vector<MapPointId>& matches) {
  return static_cast<int>(
      std::count_if(matches.begin(), matches.end(), [](MapPointId p) { return p != kNoId; }));
}

}  // namespace

const char* to_string(TrackingState state) {
  switch (state) {
    case TrackingState::kNotInitialized:
      return "not_initialized";
    case TrackingState::kTracked:
      return "tracked";
    case TrackingState::kRelocalized:
      return "relocalized";
    case TrackingState::kLost:
      return "lost";
  }
  return "unknown";
}

TrackingResult Tracker::track(const Frame& frame, MapStore& map, const KeyframeIndex* index,
                              const FrameRebuilder& rebuild) {
  TrackingResult result;
  auto start = Clock::now();
  std::optional<PoseEstimate> estimate;
  if (last_) {
    estimate = velocity_ ? track_motion_model(frame, map) : std::nullopt;
    if (!estimate) estimate = track_reference_keyframe(frame, map);
  }
  result.times.frame_to_frame_ms = ms_since(start);

  bool relocalized = false;
  if (!estimate) {
    start = Clock::now();
    const std::optional<PoseBound> bound = relocalization_bound(frame);
    Relocalization found =
        relocalize_within(frame, map, camera_, config_.relocalization, config_.pose, index, bound);
    estimate = std::move(found.estimate);
    result.relocalizations_refused = found.refused;
    if (found.first_refused) {
      result.refused_distance_m = bound->distance_m(found.first_refused->camera_from_world);
    }
    relocalized = estimate.has_value();
    if (relocalized) last_relocalization_frame_ = frame.index;
    result.times.relocalization_ms = ms_since(start);
  }

  if (estimate) {
    start = Clock::now();
    estimate = track_local_map(frame, map, *estimate, relocalized);
    if (estimate && rebuild) {
      if (auto again = rebuild_for_measured_turn(frame, map, *estimate, rebuild)) {
        result.rebuilt = std::move(again->first);
        estimate = std::move(again->second);
      }
    }
    result.times.local_map_ms = ms_since(start);
  }

  if (!estimate) {
    // Lost: the next frame starts again from relocalization, with no motion prior.
    velocity_.reset();
    last_.reset();
    result.state = TrackingState::kLost;
    return result;
  }
  result.state = relocalized ? TrackingState::kRelocalized : TrackingState::kTracked;
  result.camera_from_world = estimate->camera_from_world;
  result.matches = estimate->matches;
  result.inliers = estimate->inliers;
  if (map.has_keyframe(estimate->keyframe)) reference_keyframe_ = estimate->keyframe;
  result.reference_keyframe = reference_keyframe_;
  const Frame& used = result.rebuilt ? *result.rebuilt : frame;
  result.needs_keyframe = needs_keyframe(used, map, result);
  if (last_) velocity_ = estimate->camera_from_world * last_->camera_from_world.inverse();
  last_ = LastFrame{used, estimate->camera_from_world, estimate->matches};
  last_seen_ = LastSeen{estimate->camera_from_world, frame.timestamp_s};
  return result;
}

std::optional<PoseBound> Tracker::relocalization_bound(const Frame& frame) const {
  if (!last_seen_ || !(config_.max_speed_mps > 0.0)) return std::nullopt;
  const double lost_s = std::max(0.0, frame.timestamp_s - last_seen_->timestamp_s);
  return PoseBound{last_seen_->camera_from_world,
                   config_.relocalization_slack_m + config_.max_speed_mps * lost_s,
                   config_.relocalization_slack_deg + config_.max_turn_rate_deg_s * lost_s};
}

std::optional<std::pair<Frame, PoseEstimate>> Tracker::rebuild_for_measured_turn(
    const Frame& frame, const MapStore& map, const PoseEstimate& estimate,
    const FrameRebuilder& rebuild) const {
  if (!last_) return std::nullopt;
  const Eigen::Quaterniond measured =
      (estimate.camera_from_world * last_->camera_from_world.inverse()).rotation();
  const Eigen::Quaterniond predicted =
      velocity_ ? velocity_->rotation() : Eigen::Quaterniond::Identity();
  if (measured.angularDistance(predicted) < config_.rebuild_turn_difference_deg * M_PI / 180.0) {
    return std::nullopt;
  }
  Frame rebuilt = rebuild(measured);
  if (rebuilt.size() != frame.size()) return std::nullopt;
  std::optional<PoseEstimate> refined =
      optimize(rebuilt, map, estimate.matches, estimate.camera_from_world, 0);
  if (!refined || refined->inliers < estimate.inliers / 2) return std::nullopt;
  refined->keyframe = estimate.keyframe;
  return std::make_pair(std::move(rebuilt), std::move(*refined));
}

std::optional<Tracker::Motion> Tracker::motion() const {
  if (!velocity_ || !last_) return std::nullopt;
  return Motion{*velocity_, last_->frame.timestamp_s};
}

Tracker::State Tracker::state() const {
  return {last_, velocity_, reference_keyframe_, last_keyframe_frame_, last_relocalization_frame_};
}

void Tracker::restore(State state) {
  last_seen_.reset();
  if (state.last)
    last_seen_ = LastSeen{state.last->camera_from_world, state.last->frame.timestamp_s};
  last_ = std::move(state.last);
  velocity_ = state.velocity;
  reference_keyframe_ = state.reference_keyframe;
  last_keyframe_frame_ = state.last_keyframe_frame;
  last_relocalization_frame_ = state.last_relocalization_frame;
}

void Tracker::keyframe_inserted(const MapStore& map, KeyFrameId keyframe) {
  const KeyFrame& kf = map.keyframe(keyframe);
  reference_keyframe_ = keyframe;
  last_keyframe_frame_ = kf.frame.index;
  if (last_ && last_->frame.index == kf.frame.index) {
    last_->matches = kf.points;
    last_->camera_from_world = kf.camera_from_world;
  } else if (!last_ || last_->frame.index < kf.frame.index) {
    last_ = LastFrame{kf.frame, kf.camera_from_world, kf.points};
  }
}

std::optional<PoseEstimate> Tracker::optimize(const Frame& frame, const MapStore& map,
                                              std::vector<MapPointId> matches,
                                              const Rigid3d& initial, int min_inliers) const {
  std::vector<std::size_t> features;
  const std::vector<PoseObservation> observations =
      observations_of(frame, matches, map, camera_, features);
  const PoseOptimizationResult optimized =
      optimize_pose(observations, initial, camera_, config_.pose);
  if (optimized.inliers < min_inliers) return std::nullopt;
  std::vector<MapPointId> inliers(frame.size(), kNoId);
  for (std::size_t i = 0; i < features.size(); ++i) {
    if (optimized.inlier[i]) inliers[features[i]] = matches[features[i]];
  }
  return PoseEstimate{optimized.camera_from_world, std::move(inliers), optimized.inliers,
                      reference_keyframe_};
}

std::optional<PoseEstimate> Tracker::track_motion_model(const Frame& frame,
                                                        const MapStore& map) const {
  const Rigid3d predicted = *velocity_ * last_->camera_from_world;
  std::vector<ProjectionQuery> queries;
  for (std::size_t i = 0; i < last_->matches.size(); ++i) {
    const MapPointId p = last_->matches[i];
    if (p == kNoId || !map.has_point(p)) continue;
    const MapPoint& point = map.point(p);
    const Feature& seen = last_->frame.features[i];
    queries.push_back(
        {p, point.position_world, point.descriptor, seen.octave, 1,
         config_.motion_radius_px * camera_.level_scales[static_cast<std::size_t>(seen.octave)],
         seen.angle_rad});
  }
  std::vector<MapPointId> matches(frame.size(), kNoId);
  int found = search_by_projection(frame, predicted, camera_, queries, config_.projection, matches);
  if (found < config_.min_motion_matches) {
    // A faster turn than the model predicts: search twice as wide.
    for (ProjectionQuery& q : queries) q.radius_px *= 2.0;
    std::fill(matches.begin(), matches.end(), kNoId);
    found = search_by_projection(frame, predicted, camera_, queries, config_.projection, matches);
  }
  if (found < config_.min_motion_matches) return std::nullopt;
  return optimize(frame, map, std::move(matches), predicted, config_.min_pose_inliers);
}

std::optional<PoseEstimate> Tracker::track_reference_keyframe(const Frame& frame,
                                                              const MapStore& map) const {
  if (!map.has_keyframe(reference_keyframe_)) return std::nullopt;
  std::vector<MapPointId> matches =
      match_by_descriptor(map.keyframe(reference_keyframe_), frame, config_.descriptor);
  if (count_matches(matches) < config_.min_reference_matches) return std::nullopt;
  return optimize(frame, map, std::move(matches), last_->camera_from_world,
                  config_.min_pose_inliers);
}

std::vector<KeyFrameId> Tracker::local_keyframes(const MapStore& map,
                                                 const std::vector<MapPointId>& matches) const {
  std::map<KeyFrameId, int> sharing;  // keyframe -> matched points it observes
  for (MapPointId p : matches) {
    if (p == kNoId || !map.has_point(p)) continue;
    for (const auto& [kf, feature] : map.point(p).observations) ++sharing[kf];
  }
  std::vector<std::pair<int, KeyFrameId>> ranked;
  for (const auto& [kf, count] : sharing) ranked.push_back({-count, kf});
  std::sort(ranked.begin(), ranked.end());
  std::vector<KeyFrameId> local;
  std::set<KeyFrameId> seen;
  auto add = [&](KeyFrameId k) {
    if (k != kNoId && local.size() < config_.max_local_keyframes && map.has_keyframe(k) &&
        seen.insert(k).second) {
      local.push_back(k);
    }
  };
  for (const auto& [count, kf] : ranked) add(kf);
  const std::size_t direct = local.size();
  for (std::size_t i = 0; i < direct; ++i) {
    for (KeyFrameId k : map.best_covisible(local[i], 10)) add(k);
    const KeyFrame& kf = map.keyframe(local[i]);
    for (KeyFrameId child : kf.children) add(child);
    add(kf.parent);
  }
  return local;
}

std::optional<PoseEstimate> Tracker::track_local_map(const Frame& frame, MapStore& map,
                                                     PoseEstimate estimate,
                                                     bool relocalized) const {
  const std::vector<KeyFrameId> local = local_keyframes(map, estimate.matches);
  if (!local.empty()) estimate.keyframe = local.front();
  const bool recently_relocalized =
      last_relocalization_frame_ &&
      frame.index < *last_relocalization_frame_ + config_.recent_relocalization_frames;
  const double radius = config_.local_map_radius_px * (recently_relocalized ? 5.0 / 3.0 : 1.0);
  std::set<MapPointId> matched;
  for (MapPointId p : estimate.matches) {
    if (p == kNoId) continue;
    matched.insert(p);
    map.count_visible(p);
  }
  std::vector<ProjectionQuery> queries;
  std::set<MapPointId> queried;
  for (KeyFrameId k : local) {
    for (MapPointId p : map.keyframe(k).points) {
      if (p == kNoId || matched.contains(p) || !queried.insert(p).second) continue;
      const MapPoint& point = map.point(p);
      const auto prediction = predict_in_view(point, estimate.camera_from_world, camera_, 0.5);
      if (!prediction) continue;
      map.count_visible(p);
      const double view_factor = prediction->view_cosine > 0.998 ? 2.5 : 4.0;
      queries.push_back({p, point.position_world, point.descriptor, prediction->octave, 1,
                         radius * view_factor *
                             camera_.level_scales[static_cast<std::size_t>(prediction->octave)],
                         std::nullopt});
    }
  }
  search_by_projection(frame, estimate.camera_from_world, camera_, queries, config_.projection,
                       estimate.matches);
  const int min_inliers = relocalized || recently_relocalized
                              ? config_.min_inliers_after_relocalization
                              : config_.min_local_map_inliers;
  std::optional<PoseEstimate> refined =
      optimize(frame, map, estimate.matches, estimate.camera_from_world, 0);
  if (refined &&
      refined->inliers < config_.research_inlier_ratio * count_matches(estimate.matches)) {
    // Most matches disagree with the optimized pose: the search was made around a poor
    // prediction (a turn faster than the motion model). Search again from the optimized pose,
    // keeping its inliers, and take the second solution when it explains more.
    std::vector<MapPointId> matches = refined->matches;
    const std::set<MapPointId> kept(matches.begin(), matches.end());
    std::vector<ProjectionQuery> free;
    for (const ProjectionQuery& q : queries) {
      if (!kept.contains(q.point)) free.push_back(q);
    }
    search_by_projection(frame, refined->camera_from_world, camera_, free, config_.projection,
                         matches);
    std::optional<PoseEstimate> again =
        optimize(frame, map, std::move(matches), refined->camera_from_world, 0);
    if (again && again->inliers > refined->inliers) refined = std::move(again);
  }
  if (!refined || refined->inliers < min_inliers) return std::nullopt;
  for (MapPointId p : refined->matches) {
    if (p != kNoId) map.count_found(p);
  }
  refined->keyframe = estimate.keyframe;
  return refined;
}

bool Tracker::needs_keyframe(const Frame& frame, const MapStore& map,
                             const TrackingResult& result) const {
  if (!map.has_keyframe(reference_keyframe_)) return true;
  const int min_observations = map.keyframes().size() <= 2 ? 2 : 3;
  int reference_points = 0;
  for (MapPointId p : map.keyframe(reference_keyframe_).points) {
    if (p != kNoId && map.observation_weight(p) >= min_observations) ++reference_points;
  }
  int close_tracked = 0, close_untracked = 0;
  for (std::size_t i = 0; i < frame.size(); ++i) {
    const Feature& f = frame.features[i];
    if (!f.has_depth() || f.depth_m >= camera_.close_depth_m) continue;
    (result.matches[i] != kNoId ? close_tracked : close_untracked) += 1;
  }
  const bool need_close = close_tracked < config_.close_tracked_below &&
                          close_untracked > config_.close_untracked_above;
  const double ratio = map.keyframes().size() < 2 ? 0.4 : config_.reference_ratio;
  const bool timeout = frame.index >= last_keyframe_frame_ + config_.max_frames_between_keyframes;
  // Single-threaded mapping is always idle, so ORB-SLAM's c1b holds every frame.
  const bool weak = result.inliers < ratio * reference_points || need_close;
  const bool fast =
      config_.max_keyframe_rotation_deg > 0.0 && last_ &&
      Eigen::AngleAxisd((result.camera_from_world * last_->camera_from_world.inverse()).rotation())
              .angle() > config_.max_keyframe_rotation_deg * M_PI / 180.0;
  const bool busy =
      fast || frame.index < last_keyframe_frame_ + config_.min_frames_between_keyframes;
  if (busy && result.inliers >= config_.busy_reference_ratio * reference_points) return false;
  return (timeout || weak) && result.inliers > 15;
}

}  // namespace minemap::slam
