#include "minemap/slam/loop_closing.hpp"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numbers>
#include <random>

#include "minemap/slam/local_mapping.hpp"
#include "minemap/slam/relocalization.hpp"

namespace minemap::slam {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::set<KeyFrameId> neighbours_of(const MapStore& map, KeyFrameId keyframe) {
  std::set<KeyFrameId> out;
  for (const auto& [n, weight] : map.keyframe(keyframe).covisibility) out.insert(n);
  return out;
}

// A 3D-3D correspondence: the keyframe's feature with depth and a loop-side point.
struct Correspondence {
  std::size_t feature = 0;        // in the current keyframe
  Eigen::Vector3d point_camera;   // from its depth, in the current camera
  Eigen::Vector3d point_world;    // the loop point, in the loop's frame
  Eigen::Vector2d current_pixel;  // where the current keyframe saw it
  Eigen::Vector2d loop_pixel;     // and the loop keyframe
  double current_sigma2 = 1.0;    // octave scale^2 of the two observations
  double loop_sigma2 = 1.0;
};

std::vector<Correspondence> correspondences(const MapStore& map, const KeyFrame& current,
                                            KeyFrameId loop_id,
                                            const std::vector<MapPointId>& matches,
                                            const RgbdCamera& camera) {
  std::vector<Correspondence> out;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (matches[i] == kNoId || !map.has_point(matches[i])) continue;
    const Feature& f = current.frame.features[i];
    if (!f.has_depth()) continue;
    const MapPoint& point = map.point(matches[i]);
    const auto seen = point.observations.find(loop_id);
    if (seen == point.observations.end()) continue;
    const Feature& g = map.keyframe(loop_id).frame.features[static_cast<std::size_t>(seen->second)];
    const double s1 = camera.level_scales[static_cast<std::size_t>(f.octave)];
    const double s2 = camera.level_scales[static_cast<std::size_t>(g.octave)];
    out.push_back({i, camera.unproject(f.pixel, f.depth_m), point.position_world, f.pixel, g.pixel,
                   s1 * s1, s2 * s2});
  }
  return out;
}

// Along the live keyframes from one id to another, in the map's (drifted) poses.
double path_length(const MapStore& map, KeyFrameId from, KeyFrameId to) {
  double length = 0.0;
  std::optional<Eigen::Vector3d> previous;
  for (auto it = map.keyframes().lower_bound(from); it != map.keyframes().end() && it->first <= to;
       ++it) {
    const Eigen::Vector3d center = it->second.center_world();
    if (previous) length += (center - *previous).norm();
    previous = center;
  }
  return length;
}

// camera_from_world aligning world points to camera points (least squares, no scale).
Rigid3d align(const std::vector<const Correspondence*>& sample) {
  Eigen::Matrix3Xd world(3, static_cast<long>(sample.size()));
  Eigen::Matrix3Xd cam(3, static_cast<long>(sample.size()));
  for (std::size_t i = 0; i < sample.size(); ++i) {
    world.col(static_cast<long>(i)) = sample[i]->point_world;
    cam.col(static_cast<long>(i)) = sample[i]->point_camera;
  }
  return Rigid3d::from_matrix(Eigen::umeyama(world, cam, false));
}

std::vector<bool> inliers_of(const std::vector<Correspondence>& c, const Rigid3d& camera_from_world,
                             const Rigid3d& loop_from_world, const RgbdCamera& camera,
                             double chi2) {
  std::vector<bool> inlier(c.size(), false);
  const Rigid3d loop_from_camera = loop_from_world * camera_from_world.inverse();
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3d in_current = camera_from_world * c[i].point_world;
    const Eigen::Vector3d in_loop = loop_from_camera * c[i].point_camera;
    if (in_current.z() <= 0.0 || in_loop.z() <= 0.0) continue;
    const double e1 = (camera.project(in_current) - c[i].current_pixel).squaredNorm();
    const double e2 = (camera.project(in_loop) - c[i].loop_pixel).squaredNorm();
    inlier[i] = e1 < chi2 * c[i].current_sigma2 && e2 < chi2 * c[i].loop_sigma2;
  }
  return inlier;
}

// RANSAC over minimal samples of three; the best hypothesis refitted on its inliers.
std::optional<std::pair<Rigid3d, std::vector<bool>>> ransac_se3(
    const std::vector<Correspondence>& c, const Rigid3d& loop_from_world, const RgbdCamera& camera,
    const LoopClosingConfig& config, std::uint64_t seed) {
  if (c.size() < 3 || static_cast<int>(c.size()) < config.min_ransac_inliers) return std::nullopt;
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, c.size() - 1);
  int best_count = 0;
  std::vector<bool> best_inliers;
  for (int it = 0; it < config.ransac_iterations; ++it) {
    const std::size_t a = pick(rng), b = pick(rng), d = pick(rng);
    if (a == b || a == d || b == d) continue;
    const Eigen::Vector3d ab = c[b].point_world - c[a].point_world;
    const Eigen::Vector3d ad = c[d].point_world - c[a].point_world;
    if (ab.cross(ad).norm() < 1e-4) continue;  // (nearly) collinear: no rotation
    const Rigid3d hypothesis = align({&c[a], &c[b], &c[d]});
    std::vector<bool> inliers =
        inliers_of(c, hypothesis, loop_from_world, camera, config.ransac_chi2);
    const auto count = static_cast<int>(std::count(inliers.begin(), inliers.end(), true));
    if (count > best_count) {
      best_count = count;
      best_inliers = std::move(inliers);
    }
  }
  if (best_count < config.min_ransac_inliers) return std::nullopt;
  std::vector<const Correspondence*> kept;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (best_inliers[i]) kept.push_back(&c[i]);
  }
  return std::make_pair(align(kept), std::move(best_inliers));
}

}  // namespace

std::vector<KeyFrameId> LoopCloser::detect(const MapStore& map, const KeyframeIndex& index,
                                           KeyFrameId keyframe) const {
  const BowVector* current = index.vector_of(keyframe);
  if (current == nullptr) return {};
  const std::set<KeyFrameId> connected = neighbours_of(map, keyframe);
  double min_score = 1.0;
  for (KeyFrameId n : connected) {
    if (const BowVector* v = index.vector_of(n))
      min_score = std::min(min_score, bow_score(*current, *v));
  }
  std::map<KeyFrameId, double> candidates;
  for (const IndexMatch& m : index.scores(*current)) {
    if (m.score < min_score || connected.contains(m.keyframe) || !map.has_keyframe(m.keyframe) ||
        m.keyframe > keyframe - config_.min_keyframe_gap) {
      continue;
    }
    candidates.emplace(m.keyframe, m.score);
  }
  // Each candidate with its covisible neighbours that are candidates too.
  std::vector<std::pair<double, KeyFrameId>> groups;  // (summed score, best member)
  double best_group = 0.0;
  for (const auto& [k, score] : candidates) {
    double sum = score, best = score;
    KeyFrameId best_member = k;
    for (KeyFrameId n : map.best_covisible(k, config_.group_neighbours)) {
      const auto it = candidates.find(n);
      if (it == candidates.end()) continue;
      sum += it->second;
      if (it->second > best) std::tie(best, best_member) = std::tie(it->second, n);
    }
    groups.emplace_back(sum, best_member);
    best_group = std::max(best_group, sum);
  }
  std::sort(groups.begin(), groups.end(), [](const auto& a, const auto& b) {
    return a.first > b.first || (a.first == b.first && a.second < b.second);
  });
  std::vector<KeyFrameId> out;
  for (const auto& [sum, member] : groups) {
    if (sum < config_.group_score_ratio * best_group) break;
    if (std::find(out.begin(), out.end(), member) == out.end()) out.push_back(member);
  }
  return out;
}

std::optional<LoopVerification> LoopCloser::verify(const MapStore& map, KeyFrameId keyframe,
                                                   KeyFrameId loop) const {
  const KeyFrame& current = map.keyframe(keyframe);
  const KeyFrame& loop_kf = map.keyframe(loop);
  LoopVerification v;
  v.loop = loop;
  std::vector<MapPointId> matches = match_by_descriptor(loop_kf, current.frame, config_.descriptor);
  v.descriptor_matches = static_cast<int>(
      std::count_if(matches.begin(), matches.end(), [](MapPointId p) { return p != kNoId; }));
  if (v.descriptor_matches < config_.min_descriptor_matches) return std::nullopt;
  const std::vector<Correspondence> c = correspondences(map, current, loop, matches, camera_);
  const auto ransac = ransac_se3(c, loop_kf.camera_from_world, camera_, config_,
                                 config_.seed ^ static_cast<std::uint64_t>(keyframe * 7919 + loop));
  if (!ransac) return std::nullopt;
  v.ransac_inliers =
      static_cast<int>(std::count(ransac->second.begin(), ransac->second.end(), true));
  std::vector<MapPointId> kept(current.frame.size(), kNoId);
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (ransac->second[i]) kept[c[i].feature] = matches[c[i].feature];
  }
  std::vector<std::size_t> features;
  PoseOptimizationResult pose =
      optimize_pose(observations_of(current.frame, kept, map, camera_, features), ransac->first,
                    camera_, config_.pose);
  // The loop keyframe's neighbourhood, projected from the refined pose.
  std::set<MapPointId> taken(kept.begin(), kept.end());
  std::vector<ProjectionQuery> queries;
  std::vector<KeyFrameId> group = map.best_covisible(loop, config_.projection_neighbours);
  group.push_back(loop);
  for (KeyFrameId k : group) {
    for (MapPointId p : map.keyframe(k).points) {
      if (p == kNoId || !taken.insert(p).second) continue;
      const MapPoint& point = map.point(p);
      const auto prediction = predict_in_view(point, pose.camera_from_world, camera_, 0.5);
      if (!prediction) continue;
      queries.push_back({p, point.position_world, point.descriptor, prediction->octave, 1,
                         config_.projection_radius_px *
                             camera_.level_scales[static_cast<std::size_t>(prediction->octave)],
                         std::nullopt});
    }
  }
  search_by_projection(current.frame, pose.camera_from_world, camera_, queries, {}, kept);
  const std::vector<PoseObservation> observations =
      observations_of(current.frame, kept, map, camera_, features);
  pose = optimize_pose(observations, pose.camera_from_world, camera_, config_.pose);
  if (pose.inliers < config_.min_projection_inliers) return std::nullopt;
  v.matches.assign(current.frame.size(), kNoId);
  for (std::size_t i = 0; i < features.size(); ++i) {
    if (pose.inlier[i]) v.matches[features[i]] = kept[features[i]];
  }
  v.inliers = pose.inliers;
  v.camera_from_world = pose.camera_from_world;
  const Rigid3d change = current.camera_from_world * v.camera_from_world.inverse();
  v.correction_m = change.translation().norm();
  v.correction_deg = rotation_angle_rad(change) * 180.0 / std::numbers::pi;
  v.path_m = path_length(map, loop, keyframe);
  return v;
}

bool LoopCloser::plausible(const LoopVerification& v) const {
  return v.correction_m <= config_.max_correction_m + config_.max_correction_fraction * v.path_m &&
         v.correction_deg <=
             config_.max_correction_deg + config_.max_correction_deg_per_m * v.path_m;
}

bool LoopCloser::continues(const Pending& pending, const MapStore& map, KeyFrameId keyframe,
                           const LoopVerification& v) const {
  std::set<KeyFrameId> group = neighbours_of(map, v.loop);
  group.insert(v.loop);
  const bool overlaps = std::any_of(group.begin(), group.end(),
                                    [&](KeyFrameId k) { return pending.group.contains(k); });
  if (!overlaps) return false;
  // The pending correction applied to this keyframe against the pose verified for it.
  const Rigid3d drifted_world_from_camera = map.keyframe(keyframe).camera_from_world.inverse();
  const Rigid3d predicted = pending.corrected_from_drifted * drifted_world_from_camera;
  const Rigid3d verified = v.camera_from_world.inverse();
  const Rigid3d difference = predicted.inverse() * verified;
  return difference.translation().norm() <= config_.consistent_translation_m &&
         rotation_angle_rad(difference) <=
             config_.consistent_rotation_deg * std::numbers::pi / 180.0;
}

std::optional<LoopClosure> LoopCloser::process(MapStore& map, const KeyframeIndex& index,
                                               KeyFrameId keyframe) {
  std::optional<LoopVerification> loop = detect_loop(map, index, keyframe);
  if (!loop) return std::nullopt;
  LoopClosure closure = correct(map, keyframe, *loop);
  closure.detection_ms = detection_.ms;
  return closure;
}

std::optional<LoopVerification> LoopCloser::detect_loop(const MapStore& map,
                                                        const KeyframeIndex& index,
                                                        KeyFrameId keyframe) {
  detection_ = {};
  if (!config_.enabled || !map.has_keyframe(keyframe) ||
      map.keyframes().size() < config_.min_keyframes) {
    return std::nullopt;
  }
  if (last_loop_keyframe_ != kNoId &&
      keyframe < last_loop_keyframe_ + config_.keyframes_after_loop) {
    return std::nullopt;
  }
  const auto start = Clock::now();
  const std::vector<KeyFrameId> candidates = detect(map, index, keyframe);
  detection_.candidates = candidates.size();
  std::optional<LoopVerification> chosen;
  bool continued = false;
  for (std::size_t i = 0; i < candidates.size() && i < config_.max_verified_candidates; ++i) {
    std::optional<LoopVerification> v = verify(map, keyframe, candidates[i]);
    if (!v) continue;
    ++detection_.verified;
    if (!plausible(*v)) {
      ++detection_.implausible;
      spdlog::debug(
          "loop: keyframe {} (frame {}) against keyframe {} (frame {}): {} inliers, but a "
          "correction of {:.2f} m {:.1f} deg after {:.1f} m is beyond the drift bound",
          keyframe, map.keyframe(keyframe).frame.index, v->loop, map.keyframe(v->loop).frame.index,
          v->inliers, v->correction_m, v->correction_deg, v->path_m);
      continue;
    }
    const bool c = pending_ && continues(*pending_, map, keyframe, *v);
    if (!chosen || (c && !continued)) {
      chosen = std::move(v);
      continued = c;
    }
  }
  detection_.ms = ms_since(start);
  if (!chosen) {
    pending_.reset();
    return std::nullopt;
  }
  Pending next;
  next.group = neighbours_of(map, chosen->loop);
  next.group.insert(chosen->loop);
  next.corrected_from_drifted =
      chosen->camera_from_world.inverse() * map.keyframe(keyframe).camera_from_world;
  next.count = continued ? pending_->count + 1 : 1;
  pending_ = std::move(next);
  detection_.consistency = pending_->count;
  spdlog::debug(
      "loop: keyframe {} (frame {}) matches keyframe {} (frame {}): {} inliers, correction "
      "{:.2f} m {:.1f} deg after {:.1f} m; {} of {} in a row",
      keyframe, map.keyframe(keyframe).frame.index, chosen->loop,
      map.keyframe(chosen->loop).frame.index, chosen->inliers, chosen->correction_m,
      chosen->correction_deg, chosen->path_m, pending_->count, config_.consistency);
  if (pending_->count < config_.consistency) return std::nullopt;
  pending_.reset();
  return chosen;
}

namespace {

// The keyframe's covisible neighbours and itself, moved rigidly with the verified pose; the
// points they created (reference keyframe among them) move with them.
std::set<KeyFrameId> move_connected(MapStore& map, KeyFrameId keyframe, const Rigid3d& corrected,
                                    const std::map<KeyFrameId, Rigid3d>& before) {
  std::set<KeyFrameId> connected = neighbours_of(map, keyframe);
  connected.insert(keyframe);
  const Rigid3d world_from_current = before.at(keyframe).inverse();
  for (KeyFrameId k : connected) {
    map.set_keyframe_pose(k, before.at(k) * world_from_current * corrected);
  }
  for (const auto& [id, point] : map.points()) {
    if (!connected.contains(point.reference_keyframe)) continue;
    const KeyFrameId r = point.reference_keyframe;
    map.set_point_position(
        id, map.keyframe(r).camera_from_world.inverse() * (before.at(r) * point.position_world));
  }
  return connected;
}

// The verified matches of the keyframe, then the loop neighbourhood's points projected into
// every connected keyframe; the loop's points replace the duplicates.
int fuse_loop_points(MapStore& map, const RgbdCamera& camera, KeyFrameId keyframe,
                     const LoopVerification& v, const std::set<KeyFrameId>& connected,
                     const LoopClosingConfig& config) {
  int fused = 0;
  for (std::size_t i = 0; i < v.matches.size(); ++i) {
    const MapPointId loop_point = v.matches[i];
    if (loop_point == kNoId || !map.has_point(loop_point)) continue;
    const MapPointId existing = map.keyframe(keyframe).points[i];
    if (existing == loop_point) continue;
    if (existing != kNoId) {
      map.replace_map_point(existing, loop_point);
    } else if (!map.point(loop_point).observations.contains(keyframe)) {
      map.add_observation(loop_point, keyframe, static_cast<int>(i));
      map.update_point_statistics(loop_point);
    }
    ++fused;
  }
  std::vector<KeyFrameId> group = map.best_covisible(v.loop, config.projection_neighbours);
  group.push_back(v.loop);
  std::set<MapPointId> loop_points;
  for (KeyFrameId k : group) {
    if (connected.contains(k)) continue;
    for (MapPointId p : map.keyframe(k).points) {
      if (p != kNoId) loop_points.insert(p);
    }
  }
  const std::vector<MapPointId> candidates(loop_points.begin(), loop_points.end());
  for (KeyFrameId k : connected) {
    if (!map.has_keyframe(k)) continue;
    fused += fuse_points_into(
        map, camera, k, candidates,
        {config.fuse_radius_px, config.descriptor.max_distance, FuseWinner::kCandidate});
  }
  return fused;
}

std::vector<PoseGraphEdge> essential_edges(
    const MapStore& map, const std::map<KeyFrameId, Rigid3d>& before,
    const std::vector<std::pair<KeyFrameId, KeyFrameId>>& loops, std::size_t new_loops,
    int min_weight) {
  std::vector<PoseGraphEdge> edges;
  std::set<std::pair<KeyFrameId, KeyFrameId>> seen;
  auto add = [&](KeyFrameId a, KeyFrameId b, bool measured_now) {
    if (!map.has_keyframe(a) || !map.has_keyframe(b)) return;
    if (!seen.insert({std::min(a, b), std::max(a, b)}).second) return;
    const Rigid3d measured = measured_now ? relative_pose(map.keyframe(a).camera_from_world,
                                                          map.keyframe(b).camera_from_world)
                                          : relative_pose(before.at(a), before.at(b));
    edges.push_back({a, b, measured, 1.0});
  };
  // The new loop edges first: they are measured across the loop in the corrected poses.
  for (std::size_t i = loops.size() - new_loops; i < loops.size(); ++i) {
    add(loops[i].first, loops[i].second, true);
  }
  for (std::size_t i = 0; i + new_loops < loops.size(); ++i) {
    add(loops[i].first, loops[i].second, false);
  }
  for (const auto& [id, kf] : map.keyframes()) {
    if (kf.parent != kNoId) add(id, kf.parent, false);
    for (const auto& [n, weight] : kf.covisibility) {
      if (weight >= min_weight) add(id, n, false);
    }
  }
  return edges;
}

}  // namespace

LoopCloser::State LoopCloser::state() const {
  State s{loop_edges_, last_loop_keyframe_, pending_.has_value(), {}, Rigid3d(), 0};
  if (pending_) {
    s.pending_group.assign(pending_->group.begin(), pending_->group.end());
    s.pending_correction = pending_->corrected_from_drifted;
    s.pending_count = pending_->count;
  }
  return s;
}

void LoopCloser::restore(State state) {
  loop_edges_ = std::move(state.loop_edges);
  last_loop_keyframe_ = state.last_loop_keyframe;
  pending_.reset();
  if (state.pending) {
    pending_ = Pending{{state.pending_group.begin(), state.pending_group.end()},
                       state.pending_correction,
                       state.pending_count};
  }
}

LoopClosure LoopCloser::correct(MapStore& map, KeyFrameId keyframe, const LoopVerification& v) {
  const auto start = Clock::now();
  LoopClosure closure;
  closure.current = keyframe;
  closure.loop = v.loop;
  closure.frame_index = map.keyframe(keyframe).frame.index;
  closure.loop_frame_index = map.keyframe(v.loop).frame.index;
  closure.current_from_loop =
      v.camera_from_world * map.keyframe(v.loop).camera_from_world.inverse();
  closure.verification = v;
  std::map<KeyFrameId, Rigid3d> before;
  for (const auto& [id, kf] : map.keyframes()) before.emplace(id, kf.camera_from_world);
  const std::set<KeyFrameId> connected = move_connected(map, keyframe, v.camera_from_world, before);
  std::map<KeyFrameId, std::set<KeyFrameId>> previous;
  for (KeyFrameId k : connected) previous[k] = neighbours_of(map, k);
  const auto fusion_start = Clock::now();
  closure.fused_points = fuse_loop_points(map, camera_, keyframe, v, connected, config_);
  closure.fusion_ms = ms_since(fusion_start);
  std::size_t new_loops = 0;
  for (KeyFrameId k : connected) {
    if (!map.has_keyframe(k)) continue;
    map.update_connections(k);
    for (KeyFrameId n : neighbours_of(map, k)) {
      if (connected.contains(n) || previous[k].contains(n)) continue;
      loop_edges_.emplace_back(k, n);
      ++new_loops;
    }
  }
  if (new_loops == 0) {  // the verified match itself, when fusion made no edge
    loop_edges_.emplace_back(keyframe, v.loop);
    new_loops = 1;
  }
  closure.loop_edges = static_cast<int>(new_loops);
  std::map<KeyFrameId, Rigid3d> initial;
  for (const auto& [id, kf] : map.keyframes()) initial.emplace(id, kf.camera_from_world);
  const auto graph_start = Clock::now();
  const std::vector<PoseGraphEdge> edges =
      essential_edges(map, before, loop_edges_, new_loops, config_.essential_min_weight);
  const PoseGraphResult graph = optimize_pose_graph(initial, edges, {v.loop}, config_.pose_graph);
  closure.pose_graph_ms = ms_since(graph_start);
  closure.pose_graph_keyframes = static_cast<int>(initial.size());
  closure.pose_graph_edges = static_cast<int>(edges.size());
  for (const auto& [id, pose] : graph.camera_from_world) map.set_keyframe_pose(id, pose);
  for (const auto& [id, point] : map.points()) {
    const KeyFrameId r = point.reference_keyframe;
    map.set_point_position(
        id, graph.camera_from_world.at(r).inverse() * (initial.at(r) * point.position_world));
  }
  for (const auto& [id, kf] : map.keyframes()) {
    const Rigid3d was = before.at(id).inverse(), now = kf.camera_from_world.inverse();
    if ((was.translation() - now.translation()).norm() > 1e-9 ||
        rotation_angle_rad(was.inverse() * now) > 1e-9) {
      closure.moved.push_back({id, was, now});
    }
  }
  const Rigid3d change = before.at(keyframe) * map.keyframe(keyframe).camera_from_world.inverse();
  closure.correction_m = change.translation().norm();
  closure.correction_deg = rotation_angle_rad(change) * 180.0 / std::numbers::pi;
  last_loop_keyframe_ = keyframe;
  closure.correction_ms = ms_since(start);
  return closure;
}

}  // namespace minemap::slam
