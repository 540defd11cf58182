#include "minemap/slam/map_store.hpp"

#include <algorithm>
#include <cmath>

#include "minemap/core/error.hpp"

namespace minemap::slam {

namespace {

std::logic_error missing(const char* what, std::int64_t id) {
  return std::logic_error(std::string("map store: no ") + what + " " + std::to_string(id));
}

}  // namespace

MapStore::State MapStore::state() const {
  return {next_keyframe_id_, next_point_id_, keyframes_, points_, erased_};
}

void MapStore::restore(State state) {
  next_keyframe_id_ = state.next_keyframe_id;
  next_point_id_ = state.next_point_id;
  keyframes_ = std::move(state.keyframes);
  points_ = std::move(state.points);
  erased_ = std::move(state.erased);
}

KeyFrame& MapStore::mutable_keyframe(KeyFrameId id) {
  const auto it = keyframes_.find(id);
  if (it == keyframes_.end()) throw missing("keyframe", id);
  return it->second;
}

MapPoint& MapStore::mutable_point(MapPointId id) {
  const auto it = points_.find(id);
  if (it == points_.end()) throw missing("map point", id);
  return it->second;
}

const KeyFrame& MapStore::keyframe(KeyFrameId id) const {
  const auto it = keyframes_.find(id);
  if (it == keyframes_.end()) throw missing("keyframe", id);
  return it->second;
}

const MapPoint& MapStore::point(MapPointId id) const {
  const auto it = points_.find(id);
  if (it == points_.end()) throw missing("map point", id);
  return it->second;
}

KeyFrameId MapStore::add_keyframe(Frame frame, const Rigid3d& camera_from_world) {
  KeyFrame kf;
  kf.id = next_keyframe_id_++;
  kf.points.assign(frame.size(), kNoId);
  kf.frame = std::move(frame);
  kf.camera_from_world = camera_from_world;
  const KeyFrameId id = kf.id;
  keyframes_.emplace(id, std::move(kf));
  return id;
}

MapPointId MapStore::add_map_point(const Eigen::Vector3d& position_world, KeyFrameId reference) {
  MapPoint p;
  p.id = next_point_id_++;
  p.position_world = position_world;
  p.reference_keyframe = reference;
  p.first_keyframe = reference;
  const MapPointId id = p.id;
  points_.emplace(id, p);
  return id;
}

void MapStore::add_observation(MapPointId point_id, KeyFrameId keyframe_id, int feature) {
  KeyFrame& kf = mutable_keyframe(keyframe_id);
  MapPoint& p = mutable_point(point_id);
  const MapPointId previous = kf.points.at(static_cast<std::size_t>(feature));
  if (previous == point_id) return;
  if (p.observations.contains(keyframe_id)) return;  // one feature per keyframe and point
  if (previous != kNoId) erase_observation(previous, keyframe_id);
  p.observations[keyframe_id] = feature;
  kf.points[static_cast<std::size_t>(feature)] = point_id;
}

void MapStore::erase_observation(MapPointId point_id, KeyFrameId keyframe_id) {
  MapPoint& p = mutable_point(point_id);
  const auto it = p.observations.find(keyframe_id);
  if (it == p.observations.end()) return;
  mutable_keyframe(keyframe_id).points[static_cast<std::size_t>(it->second)] = kNoId;
  p.observations.erase(it);
  if (p.observations.empty()) {
    points_.erase(point_id);
    return;
  }
  if (p.reference_keyframe == keyframe_id) p.reference_keyframe = p.observations.begin()->first;
}

void MapStore::erase_map_point(MapPointId point_id) {
  MapPoint& p = mutable_point(point_id);
  for (const auto& [kf_id, feature] : p.observations) {
    mutable_keyframe(kf_id).points[static_cast<std::size_t>(feature)] = kNoId;
  }
  points_.erase(point_id);
}

void MapStore::replace_map_point(MapPointId old_id, MapPointId new_id) {
  if (old_id == new_id) return;
  const MapPoint old_point = point(old_id);
  MapPoint& target = mutable_point(new_id);
  for (const auto& [kf_id, feature] : old_point.observations) {
    KeyFrame& kf = mutable_keyframe(kf_id);
    if (target.observations.contains(kf_id)) {
      kf.points[static_cast<std::size_t>(feature)] = kNoId;
    } else {
      kf.points[static_cast<std::size_t>(feature)] = new_id;
      target.observations[kf_id] = feature;
    }
  }
  target.visible += old_point.visible;
  target.found += old_point.found;
  points_.erase(old_id);
  update_point_statistics(new_id);
}

void MapStore::erase_keyframe(KeyFrameId keyframe_id) {
  const KeyFrame kf = keyframe(keyframe_id);
  if (kf.parent == kNoId) throw std::logic_error("map store: the root keyframe cannot be erased");
  for (MapPointId p : kf.points) {
    if (p != kNoId && has_point(p)) erase_observation(p, keyframe_id);
  }
  for (const auto& [neighbour, weight] : kf.covisibility) {
    mutable_keyframe(neighbour).covisibility.erase(keyframe_id);
  }
  KeyFrame& parent = mutable_keyframe(kf.parent);
  parent.children.erase(keyframe_id);
  for (KeyFrameId child : kf.children) {
    mutable_keyframe(child).parent = kf.parent;
    parent.children.insert(child);
  }
  erased_[keyframe_id] = {kf.parent, parent.camera_from_world * kf.camera_from_world.inverse()};
  keyframes_.erase(keyframe_id);
}

void MapStore::set_keyframe_pose(KeyFrameId keyframe_id, const Rigid3d& camera_from_world) {
  mutable_keyframe(keyframe_id).camera_from_world = camera_from_world;
}

void MapStore::set_point_position(MapPointId point_id, const Eigen::Vector3d& position_world) {
  mutable_point(point_id).position_world = position_world;
}

void MapStore::count_visible(MapPointId point_id, int n) { mutable_point(point_id).visible += n; }
void MapStore::count_found(MapPointId point_id, int n) { mutable_point(point_id).found += n; }

void MapStore::update_point_statistics(MapPointId point_id) {
  MapPoint& p = mutable_point(point_id);
  std::vector<Descriptor> descriptors;
  Eigen::Vector3d direction_sum = Eigen::Vector3d::Zero();
  for (const auto& [kf_id, feature] : p.observations) {
    const KeyFrame& kf = keyframe(kf_id);
    descriptors.push_back(kf.frame.descriptors[static_cast<std::size_t>(feature)]);
    direction_sum += (p.position_world - kf.center_world()).normalized();
  }
  if (descriptors.empty()) return;
  if (!p.observations.contains(p.reference_keyframe))
    p.reference_keyframe = p.observations.begin()->first;
  p.viewing_direction = direction_sum.normalized();
  int best_median = 1 << 30;
  for (const Descriptor& candidate : descriptors) {
    std::vector<int> distances;
    for (const Descriptor& other : descriptors)
      distances.push_back(hamming_distance(candidate, other));
    std::nth_element(distances.begin(), distances.begin() + static_cast<long>(distances.size() / 2),
                     distances.end());
    const int median = distances[distances.size() / 2];
    if (median < best_median) {
      best_median = median;
      p.descriptor = candidate;
    }
  }
  const KeyFrame& reference = keyframe(p.reference_keyframe);
  const int octave =
      reference.frame.features[static_cast<std::size_t>(p.observations.at(p.reference_keyframe))]
          .octave;
  const double distance = (p.position_world - reference.center_world()).norm();
  p.max_distance_m = distance * std::pow(config_.scale_factor, octave);
  p.min_distance_m = p.max_distance_m / std::pow(config_.scale_factor, config_.levels - 1);
}

void MapStore::update_connections(KeyFrameId keyframe_id) {
  KeyFrame& kf = mutable_keyframe(keyframe_id);
  std::map<KeyFrameId, int> counts;
  for (MapPointId p : kf.points) {
    if (p == kNoId) continue;
    for (const auto& [other, feature] : point(p).observations) {
      if (other != keyframe_id) ++counts[other];
    }
  }
  std::map<KeyFrameId, int> edges;
  KeyFrameId best = kNoId;
  int best_weight = 0;
  for (const auto& [other, weight] : counts) {
    if (weight >= config_.covisibility_min_weight) edges[other] = weight;
    if (weight > best_weight) best_weight = weight, best = other;
  }
  if (edges.empty() && best != kNoId) edges[best] = best_weight;
  for (const auto& [other, weight] : kf.covisibility) {
    if (!edges.contains(other)) mutable_keyframe(other).covisibility.erase(keyframe_id);
  }
  for (const auto& [other, weight] : edges)
    mutable_keyframe(other).covisibility[keyframe_id] = weight;
  kf.covisibility = edges;
  const bool is_root = keyframes_.begin()->first == keyframe_id;
  if (kf.parent == kNoId && !is_root) {
    // Without shared points the newest older keyframe keeps the tree connected.
    KeyFrameId parent = best;
    if (parent == kNoId) parent = std::prev(keyframes_.find(keyframe_id))->first;
    kf.parent = parent;
    mutable_keyframe(parent).children.insert(keyframe_id);
  }
}

int MapStore::observation_weight(MapPointId point_id) const {
  int weight = 0;
  for (const auto& [kf_id, feature] : point(point_id).observations) {
    weight += keyframe(kf_id).frame.features[static_cast<std::size_t>(feature)].has_depth() ? 2 : 1;
  }
  return weight;
}

std::vector<KeyFrameId> MapStore::best_covisible(KeyFrameId keyframe_id, std::size_t n) const {
  std::vector<std::pair<int, KeyFrameId>> ranked;
  for (const auto& [other, weight] : keyframe(keyframe_id).covisibility)
    ranked.push_back({-weight, other});
  std::sort(ranked.begin(), ranked.end());
  std::vector<KeyFrameId> best;
  for (std::size_t i = 0; i < ranked.size() && i < n; ++i) best.push_back(ranked[i].second);
  return best;
}

std::optional<Rigid3d> MapStore::world_from_keyframe(KeyFrameId keyframe_id) const {
  Rigid3d keyframe_from_current;  // accumulates the chain of erased keyframes
  KeyFrameId id = keyframe_id;
  while (true) {
    if (const auto live = keyframes_.find(id); live != keyframes_.end()) {
      return live->second.camera_from_world.inverse() * keyframe_from_current;
    }
    const auto erased = erased_.find(id);
    if (erased == erased_.end()) return std::nullopt;
    keyframe_from_current = erased->second.parent_from_keyframe * keyframe_from_current;
    id = erased->second.parent;
  }
}

std::vector<std::string> MapStore::invariant_violations() const {
  std::vector<std::string> problems;
  auto report = [&](const std::string& what) { problems.push_back(what); };
  for (const auto& [id, p] : points_) {
    if (p.observations.empty()) report("point " + std::to_string(id) + " has no observation");
    for (const auto& [kf_id, feature] : p.observations) {
      const auto kf = keyframes_.find(kf_id);
      if (kf == keyframes_.end() || kf->second.points.at(static_cast<std::size_t>(feature)) != id) {
        report("point " + std::to_string(id) + " observation in keyframe " + std::to_string(kf_id) +
               " not mirrored");
      }
    }
    if (!p.observations.contains(p.reference_keyframe)) {
      report("point " + std::to_string(id) + " reference keyframe does not observe it");
    }
  }
  for (const auto& [id, kf] : keyframes_) {
    for (std::size_t i = 0; i < kf.points.size(); ++i) {
      if (kf.points[i] == kNoId) continue;
      const auto p = points_.find(kf.points[i]);
      if (p == points_.end() || p->second.observations.count(id) == 0 ||
          p->second.observations.at(id) != static_cast<int>(i)) {
        report("keyframe " + std::to_string(id) + " feature " + std::to_string(i) +
               " not mirrored");
      }
    }
    for (const auto& [other, weight] : kf.covisibility) {
      const auto o = keyframes_.find(other);
      if (o == keyframes_.end() || !o->second.covisibility.contains(id) ||
          o->second.covisibility.at(id) != weight) {
        report("covisibility " + std::to_string(id) + "-" + std::to_string(other) +
               " not symmetric");
      }
    }
    KeyFrameId walker = kf.parent;
    for (std::size_t steps = 0; walker != kNoId; ++steps) {
      const auto parent = keyframes_.find(walker);
      if (parent == keyframes_.end() || steps > keyframes_.size()) {
        report("keyframe " + std::to_string(id) + " spanning tree broken");
        break;
      }
      walker = parent->second.parent;
    }
    if (kf.parent != kNoId && keyframes_.contains(kf.parent) &&
        !keyframes_.at(kf.parent).children.contains(id)) {
      report("keyframe " + std::to_string(id) + " missing from its parent's children");
    }
  }
  return problems;
}

}  // namespace minemap::slam
