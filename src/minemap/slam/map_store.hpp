#pragma once
// The one owner of the sparse map: keyframes, map points, their observations, the
// covisibility graph and the spanning tree. It hands out ids; entities refer to each other
// only by id, so the map can be copied, snapshotted or handed to another stage whole.

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "minemap/geometry/rigid3.hpp"
#include "minemap/slam/frame.hpp"

namespace minemap::slam {

using KeyFrameId = std::int64_t;
using MapPointId = std::int64_t;
inline constexpr std::int64_t kNoId = -1;

struct KeyFrame {
  KeyFrameId id = kNoId;
  Frame frame;
  Rigid3d camera_from_world;
  std::vector<MapPointId> points;          // per feature; kNoId where none
  std::map<KeyFrameId, int> covisibility;  // neighbour -> shared points (weight >= threshold)
  KeyFrameId parent = kNoId;               // spanning tree
  std::set<KeyFrameId> children;

  [[nodiscard]] Eigen::Vector3d center_world() const {
    return camera_from_world.inverse().translation();
  }
};

struct MapPoint {
  MapPointId id = kNoId;
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();
  Descriptor descriptor{};
  std::map<KeyFrameId, int> observations;                        // keyframe -> feature index
  Eigen::Vector3d viewing_direction = Eigen::Vector3d::UnitZ();  // mean, unit, world frame
  double min_distance_m = 0.0, max_distance_m = 0.0;             // scale-invariance range
  KeyFrameId reference_keyframe = kNoId;
  KeyFrameId first_keyframe = kNoId;
  int visible = 1;  // frames where it was predicted in view
  int found = 1;    // frames where it was matched

  [[nodiscard]] double found_ratio() const { return static_cast<double>(found) / visible; }
};

struct MapStoreConfig {
  int covisibility_min_weight = 15;  // ORB-SLAM's edge threshold
  double scale_factor = 1.2;         // of the ORB pyramid, for the distance range
  int levels = 8;
};

class MapStore {
 public:
  // A removed keyframe, kept as a pose relative to the parent it had (world_from_keyframe).
  struct ErasedKeyFrame {
    KeyFrameId parent = kNoId;
    Rigid3d parent_from_keyframe;
  };
  // Everything the store holds, for saving and restoring it whole (slam/map_file.hpp).
  struct State {
    KeyFrameId next_keyframe_id = 0;
    MapPointId next_point_id = 0;
    std::map<KeyFrameId, KeyFrame> keyframes;
    std::map<MapPointId, MapPoint> points;
    std::map<KeyFrameId, ErasedKeyFrame> erased;
  };

  explicit MapStore(MapStoreConfig config = {}) : config_(config) {}

  [[nodiscard]] State state() const;
  // Replaces the whole content; the caller has checked the state (map_file.cpp does).
  void restore(State state);

  // Takes the frame and pose; returns the new id. Points are attached separately.
  KeyFrameId add_keyframe(Frame frame, const Rigid3d& camera_from_world);
  MapPointId add_map_point(const Eigen::Vector3d& position_world, KeyFrameId reference);
  void add_observation(MapPointId point, KeyFrameId keyframe, int feature);
  void erase_observation(MapPointId point, KeyFrameId keyframe);
  void erase_map_point(MapPointId point);
  // Replaces `old_point` by `new_point` in every keyframe (duplicate fusion).
  void replace_map_point(MapPointId old_point, MapPointId new_point);
  // Removes a keyframe; its children move to its parent, and its pose is kept relative
  // to that parent so frames tracked against it still resolve (see world_from_keyframe).
  void erase_keyframe(KeyFrameId keyframe);

  void set_keyframe_pose(KeyFrameId keyframe, const Rigid3d& camera_from_world);
  void set_point_position(MapPointId point, const Eigen::Vector3d& position_world);
  void count_visible(MapPointId point, int n = 1);
  void count_found(MapPointId point, int n = 1);
  // Representative descriptor (the one with least median distance to the others),
  // mean viewing direction and the valid distance range, from the observations.
  void update_point_statistics(MapPointId point);
  // Recomputes the keyframe's covisibility edges (both ends) and, for a keyframe without
  // one yet, its spanning-tree parent.
  void update_connections(KeyFrameId keyframe);

  [[nodiscard]] bool has_keyframe(KeyFrameId id) const { return keyframes_.contains(id); }
  [[nodiscard]] bool has_point(MapPointId id) const { return points_.contains(id); }
  [[nodiscard]] const KeyFrame& keyframe(KeyFrameId id) const;
  [[nodiscard]] const MapPoint& point(MapPointId id) const;
  [[nodiscard]] const std::map<KeyFrameId, KeyFrame>& keyframes() const { return keyframes_; }
  [[nodiscard]] const std::map<MapPointId, MapPoint>& points() const { return points_; }
  // Up to n neighbours by decreasing weight (ties by id).
  // Observations counted as ORB-SLAM does: 2 for one with depth (it constrains the point
  // in 3D), 1 without.
  [[nodiscard]] int observation_weight(MapPointId point) const;
  [[nodiscard]] std::vector<KeyFrameId> best_covisible(KeyFrameId keyframe, std::size_t n) const;
  // For live and erased keyframes alike; nullopt for an id never handed out.
  [[nodiscard]] std::optional<Rigid3d> world_from_keyframe(KeyFrameId keyframe) const;
  // Empty when consistent: observations both ways, covisibility symmetric, tree acyclic.
  [[nodiscard]] std::vector<std::string> invariant_violations() const;

 private:
  KeyFrame& mutable_keyframe(KeyFrameId id);
  MapPoint& mutable_point(MapPointId id);

  MapStoreConfig config_;
  KeyFrameId next_keyframe_id_ = 0;
  MapPointId next_point_id_ = 0;
  std::map<KeyFrameId, KeyFrame> keyframes_;
  std::map<MapPointId, MapPoint> points_;
  std::map<KeyFrameId, ErasedKeyFrame> erased_;
};

}  // namespace minemap::slam
