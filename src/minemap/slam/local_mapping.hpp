#pragma once
// Local mapping: turns a new keyframe into map: attaches its tracked points, creates points
// from depth, fuses duplicates with covisible keyframes, culls doubtful recent points, runs
// local bundle adjustment and removes keyframes whose points others already see.

#include <functional>
#include <vector>

#include "minemap/slam/bundle_adjustment.hpp"
#include "minemap/slam/frame.hpp"
#include "minemap/slam/map_store.hpp"
#include "minemap/slam/triangulation.hpp"

namespace minemap::slam {

struct LocalMappingConfig {
  LocalBundleAdjustmentConfig bundle_adjustment;
  TriangulationConfig triangulation;
  // New points from two views besides those from depth. Needed where depth is unreliable (a
  // dusty roadway is lost without it); neutral on fr1_rpy (docs/slam.md, Results).
  bool triangulate = true;
  std::size_t min_new_points = 100;  // from depth, closest first, even beyond close depth
  std::size_t fuse_neighbours = 10;  // best covisible keyframes (plus 5 of each of theirs)
  double fuse_radius_px = 3.0;       // times the octave scale
  int fuse_max_distance = 50;
  double recent_min_found_ratio = 0.25;  // ORB-SLAM's recent-point culling
  int recent_min_observations = 3;       // weighted (MapStore::observation_weight), kept above
  double redundant_fraction = 0.9;       // keyframe culling
  int redundant_observers = 3;
};

struct LocalMappingStats {
  KeyFrameId keyframe = kNoId;
  int new_points = 0;  // from depth
  int triangulated = 0;
  int fused = 0;
  int culled_points = 0;
  int culled_keyframes = 0;
  LocalBundleAdjustmentResult bundle_adjustment;
};

// Projects candidate points into a keyframe and fuses each with the feature it finds there
// (within radius_px x the octave's scale, descriptor distance <= max_distance, and the chi-square
// test): the point is added where the feature has none, else the two points become one, the
// more observed one (kMoreObserved, local mapping) or always the candidate (kCandidate: loop
// closing keeps the loop's older points). Returns how many were fused.
enum class FuseWinner { kMoreObserved, kCandidate };
struct FuseSearch {
  double radius_px = 3.0;
  int max_distance = 50;
  FuseWinner winner = FuseWinner::kMoreObserved;
};
int fuse_points_into(MapStore& map, const RgbdCamera& camera, KeyFrameId target,
                     const std::vector<MapPointId>& candidates, const FuseSearch& search);

class LocalMapper {
 public:
  LocalMapper(LocalMappingConfig config, RgbdCamera camera)
      : config_(config), camera_(std::move(camera)) {}

  // matches: per feature of frame, the tracked map point (kNoId if none). With
  // all_depth_points every feature with depth becomes a point (map initialization).
  LocalMappingStats process(MapStore& map, Frame frame, const Rigid3d& camera_from_world,
                            const std::vector<MapPointId>& matches, bool all_depth_points);
  // process() in two steps, for the threaded mode, which publishes the map between them:
  // insert() adds the keyframe, its observations and new points (what tracking needs next);
  // refine() fuses duplicates, runs local bundle adjustment and culls keyframes.
  LocalMappingStats insert(MapStore& map, Frame frame, const Rigid3d& camera_from_world,
                           const std::vector<MapPointId>& matches, bool all_depth_points);
  // stop_requested, when given, can end the bundle adjustment early (threaded mode).
  void refine(MapStore& map, LocalMappingStats& stats,
              const std::function<bool()>& stop_requested = {});

  // What local mapping carries between keyframes, for saving and restoring it
  // (slam/map_file.hpp).
  struct State {
    std::vector<MapPointId> recent_points;  // created recently, not yet confirmed
  };
  [[nodiscard]] State state() const { return {recent_points_}; }
  void restore(State state) { recent_points_ = std::move(state.recent_points); }

 private:
  int create_points_from_depth(MapStore& map, KeyFrameId keyframe, bool all_depth_points);
  int cull_recent_points(MapStore& map, KeyFrameId newest);
  int fuse_into(MapStore& map, KeyFrameId target, const std::vector<MapPointId>& candidates);
  int fuse_with_neighbours(MapStore& map, KeyFrameId keyframe);
  int cull_redundant_keyframes(MapStore& map, KeyFrameId newest);

  LocalMappingConfig config_;
  RgbdCamera camera_;
  std::vector<MapPointId> recent_points_;  // created recently, not yet confirmed
};

}  // namespace minemap::slam
