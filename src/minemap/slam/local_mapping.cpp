#include "minemap/slam/local_mapping.hpp"

#include <algorithm>
#include <set>

#include "minemap/slam/matcher.hpp"

namespace minemap::slam {

LocalMappingStats LocalMapper::process(MapStore& map, Frame frame, const Rigid3d& camera_from_world,
                                       const std::vector<MapPointId>& matches,
                                       bool all_depth_points) {
  LocalMappingStats stats =
      insert(map, std::move(frame), camera_from_world, matches, all_depth_points);
  refine(map, stats);
  return stats;
}

LocalMappingStats LocalMapper::insert(MapStore& map, Frame frame, const Rigid3d& camera_from_world,
                                      const std::vector<MapPointId>& matches,
                                      bool all_depth_points) {
  LocalMappingStats stats;
  const KeyFrameId kf = map.add_keyframe(std::move(frame), camera_from_world);
  stats.keyframe = kf;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (matches[i] == kNoId || !map.has_point(matches[i])) continue;
    map.add_observation(matches[i], kf, static_cast<int>(i));
  }
  for (MapPointId p : map.keyframe(kf).points) {
    if (p != kNoId) map.update_point_statistics(p);
  }
  map.update_connections(kf);
  stats.culled_points = cull_recent_points(map, kf);
  stats.new_points = create_points_from_depth(map, kf, all_depth_points);
  return stats;
}

void LocalMapper::refine(MapStore& map, LocalMappingStats& stats,
                         const std::function<bool()>& stop_requested) {
  const KeyFrameId kf = stats.keyframe;
  if (map.keyframes().size() < 2 || !map.has_keyframe(kf)) return;
  if (config_.triangulate) {
    const std::vector<MapPointId> triangulated =
        triangulate_new_points(map, kf, camera_, config_.triangulation);
    recent_points_.insert(recent_points_.end(), triangulated.begin(), triangulated.end());
    stats.triangulated = static_cast<int>(triangulated.size());
  }
  stats.fused = fuse_with_neighbours(map, kf);
  if (map.keyframes().size() > 2) {
    LocalBundleAdjustmentConfig bundle_adjustment = config_.bundle_adjustment;
    bundle_adjustment.stop_requested = stop_requested;
    stats.bundle_adjustment = local_bundle_adjustment(map, kf, camera_, bundle_adjustment);
  }
  stats.culled_keyframes = cull_redundant_keyframes(map, kf);
}

int LocalMapper::create_points_from_depth(MapStore& map, KeyFrameId kf_id, bool all_depth_points) {
  const KeyFrame& kf = map.keyframe(kf_id);
  std::vector<std::pair<double, int>> by_depth;
  for (std::size_t i = 0; i < kf.frame.size(); ++i) {
    const Feature& f = kf.frame.features[i];
    if (f.has_depth() && kf.points[i] == kNoId)
      by_depth.push_back({f.depth_m, static_cast<int>(i)});
  }
  std::sort(by_depth.begin(), by_depth.end());
  const Rigid3d world_from_camera = kf.camera_from_world.inverse();
  int created = 0;
  for (const auto& [depth, index] : by_depth) {
    const bool wanted = all_depth_points || depth < camera_.close_depth_m ||
                        static_cast<std::size_t>(created) < config_.min_new_points;
    if (!wanted) break;
    const Feature& f = map.keyframe(kf_id).frame.features[static_cast<std::size_t>(index)];
    const MapPointId p =
        map.add_map_point(world_from_camera * camera_.unproject(f.pixel, depth), kf_id);
    map.add_observation(p, kf_id, index);
    map.update_point_statistics(p);
    recent_points_.push_back(p);
    ++created;
  }
  return created;
}

int LocalMapper::cull_recent_points(MapStore& map, KeyFrameId newest) {
  int culled = 0;
  std::vector<MapPointId> still_recent;
  for (MapPointId p : recent_points_) {
    if (!map.has_point(p)) continue;
    const MapPoint& point = map.point(p);
    const KeyFrameId age = newest - point.first_keyframe;
    if (point.found_ratio() < config_.recent_min_found_ratio ||
        (age >= 2 && map.observation_weight(p) <= config_.recent_min_observations)) {
      map.erase_map_point(p);
      ++culled;
    } else if (age < 3) {
      still_recent.push_back(p);
    }
  }
  recent_points_ = std::move(still_recent);
  return culled;
}

int fuse_points_into(MapStore& map, const RgbdCamera& camera, KeyFrameId target_id,
                     const std::vector<MapPointId>& candidates, const FuseSearch& search) {
  int fused = 0;
  for (MapPointId p : candidates) {
    if (!map.has_point(p)) continue;
    const KeyFrame& target = map.keyframe(target_id);
    const MapPoint& point = map.point(p);
    if (point.observations.contains(target_id)) continue;
    const auto prediction = predict_in_view(point, target.camera_from_world, camera, 0.5);
    if (!prediction) continue;
    const double radius =
        search.radius_px * camera.level_scales[static_cast<std::size_t>(prediction->octave)];
    const WindowMatch m =
        best_in_window(target.frame, prediction->pixel, prediction->u_right, radius,
                       prediction->octave - 1, prediction->octave + 1, point.descriptor, {});
    if (m.feature < 0 || m.distance > search.max_distance) continue;
    const Feature& f = target.frame.features[static_cast<std::size_t>(m.feature)];
    const double information = camera.level_information[static_cast<std::size_t>(f.octave)];
    Eigen::Vector3d error(
        f.pixel.x() - prediction->pixel.x(), f.pixel.y() - prediction->pixel.y(),
        f.has_depth() ? std::sqrt(f.stereo_weight) * (f.u_right - prediction->u_right) : 0.0);
    if (error.squaredNorm() * information > (f.has_depth() ? 7.815 : 5.991)) continue;
    const MapPointId existing = target.points[static_cast<std::size_t>(m.feature)];
    if (existing == kNoId) {
      map.add_observation(p, target_id, m.feature);
      map.update_point_statistics(p);
    } else if (search.winner == FuseWinner::kMoreObserved &&
               map.point(existing).observations.size() > point.observations.size()) {
      map.replace_map_point(p, existing);
    } else {
      map.replace_map_point(existing, p);
    }
    ++fused;
  }
  return fused;
}

int LocalMapper::fuse_into(MapStore& map, KeyFrameId target_id,
                           const std::vector<MapPointId>& candidates) {
  return fuse_points_into(
      map, camera_, target_id, candidates,
      {config_.fuse_radius_px, config_.fuse_max_distance, FuseWinner::kMoreObserved});
}

int LocalMapper::fuse_with_neighbours(MapStore& map, KeyFrameId kf) {
  std::vector<KeyFrameId> neighbours = map.best_covisible(kf, config_.fuse_neighbours);
  std::set<KeyFrameId> targets(neighbours.begin(), neighbours.end());
  for (KeyFrameId n : neighbours) {
    for (KeyFrameId second : map.best_covisible(n, 5)) targets.insert(second);
  }
  targets.erase(kf);
  int fused = 0;
  for (KeyFrameId target : targets) {
    std::vector<MapPointId> own;
    for (MapPointId p : map.keyframe(kf).points) {
      if (p != kNoId) own.push_back(p);
    }
    fused += fuse_into(map, target, own);
  }
  std::set<MapPointId> theirs;
  for (KeyFrameId target : targets) {
    for (MapPointId p : map.keyframe(target).points) {
      if (p != kNoId) theirs.insert(p);
    }
  }
  fused += fuse_into(map, kf, std::vector<MapPointId>(theirs.begin(), theirs.end()));
  for (MapPointId p : map.keyframe(kf).points) {
    if (p != kNoId) map.update_point_statistics(p);
  }
  map.update_connections(kf);
  return fused;
}

int LocalMapper::cull_redundant_keyframes(MapStore& map, KeyFrameId newest) {
  int culled = 0;
  const KeyFrameId root = map.keyframes().begin()->first;
  for (KeyFrameId k : map.best_covisible(newest, 1000)) {
    if (k == root || k == newest || !map.has_keyframe(k)) continue;
    const KeyFrame& kf = map.keyframe(k);
    int points = 0, redundant = 0;
    for (std::size_t i = 0; i < kf.points.size(); ++i) {
      const MapPointId p = kf.points[i];
      const Feature& f = kf.frame.features[i];
      if (p == kNoId || !f.has_depth() || f.depth_m > camera_.close_depth_m) continue;
      ++points;
      const MapPoint& point = map.point(p);
      if (map.observation_weight(p) <= config_.redundant_observers) continue;
      int observers = 0;
      for (const auto& [other, feature] : point.observations) {
        if (other == k) continue;
        if (map.keyframe(other).frame.features[static_cast<std::size_t>(feature)].octave <=
            f.octave + 1) {
          ++observers;
        }
      }
      if (observers >= config_.redundant_observers) ++redundant;
    }
    if (points > 0 && redundant > config_.redundant_fraction * points) {
      map.erase_keyframe(k);
      ++culled;
    }
  }
  return culled;
}

}  // namespace minemap::slam
