#pragma once
// The occupancy map of a run that follows the SLAM poses. Each integrated depth frame is
// kept (subsampled, compressed) with its anchor: the keyframe it was tracked against and
// its pose relative to that keyframe. A frame is integrated once its keyframe has settled
// (a few keyframes later, when local bundle adjustment has mostly stopped moving it).
// When a keyframe has moved by more than a threshold since its frames were placed, the
// part of the map those frames touch (their old and new placement) is rebuilt: every kept
// frame that reaches that region is integrated again, in the original order, into a
// scratch map, whose blocks then replace the map's. Because a voxel's value is the ordered
// fold of the frames that touch it, the rebuilt blocks equal a map built from scratch with
// the current poses.

#include <functional>
#include <map>
#include <optional>
#include <vector>

#include "minemap/cloud/ray_grid.hpp"
#include "minemap/geometry/camera.hpp"
#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::pipeline {

struct PoseFollowingConfig {
  occupancy::OccupancyConfig occupancy;
  // Depth is kept as 16-bit integers of 0.2 mm (far readings beyond 13.1 m as 13.1 m,
  // which only carve free space as any reading beyond max_range_m does), so max_range_m
  // must lie in (0, 13].
  // Every stride-th pixel in u and v is integrated (2: 320x240 of a 640x480 camera; at the
  // occupancy range of 5 m such a pixel covers 2.2 cm, under half a 5 cm voxel).
  int depth_stride = 2;
  // A keyframe's frames are placed once this many newer keyframes exist (or at finish()):
  // local bundle adjustment keeps moving a keyframe while it is in the window of its newest
  // covisible ones. With 4, the 100 m roadway re-placed 328 keyframes during the run
  // (2569 frames integrated again for 718 placed).
  int settle_keyframes = 8;
  // During the run, a placed keyframe that has moved more than this is re-placed (its
  // region rebuilt): bundle adjustment's late corrections and loop closures, not its
  // millimetre jitter.
  double move_threshold_m = 0.02;
  double move_threshold_deg = 0.5;
  // At finish(), far finer thresholds: voxels on surfaces flip under any shift (measured on
  // a simulated roadway: 4 mm and 0.1 degrees on every keyframe changed 1.1 % of the
  // observed voxels, 0.8 mm and 0.015 degrees still 0.24 %), so the final map re-places
  // every keyframe that moved at all (0.1 mm, 0.001 degrees: numerical noise).
  double finish_threshold_m = 1e-4;
  double finish_threshold_deg = 1e-3;
  // Work per update() call (0: all of it at once): at most this many stored frames placed in
  // the map, and at most this many integrated again into a rebuild's scratch map, the rebuild
  // going on over the next calls while placing waits for its blocks to be swapped in. The
  // result is the same map as all at once, only later. Realtime runs bound it, so that no
  // single frame's update stalls tracking: a re-placement early in the 100 m roadway integrates
  // 40-70 frames again (1-2 s at once).
  std::size_t max_frames_per_update = 0;
};

struct RebuildStats {
  std::size_t keyframes_moved = 0;
  std::size_t frames_reintegrated = 0;
  std::size_t blocks_replaced = 0;
  double seconds = 0.0;
};

// world_from_keyframe for a keyframe id; nullopt for an id the SLAM map does not know.
using KeyframePoses = std::function<std::optional<Rigid3d>(std::int64_t keyframe)>;

class PoseFollowingMap {
 public:
  // camera: the depth camera (the depth images handed in are registered to it).
  PoseFollowingMap(const PinholeCamera& camera, PoseFollowingConfig config = {});

  // Keeps a depth frame (CV_32FC1 metres) anchored to a keyframe; integrated later.
  void add_frame(const cv::Mat& depth_m, std::int64_t keyframe,
                 const Rigid3d& keyframe_from_camera);
  // Integrates the frames whose keyframes have settled (newest_keyframe: the highest id
  // the SLAM map has) and re-places the keyframes that moved. Call after each frame or
  // keyframe; cheap when there is nothing to do.
  RebuildStats update(const KeyframePoses& poses, std::int64_t newest_keyframe);
  // Integrates every frame still waiting and re-places whatever moved: afterwards the map
  // agrees with one built from scratch with the current poses (up to the thresholds).
  RebuildStats finish(const KeyframePoses& poses);

  [[nodiscard]] const occupancy::OccupancyMap& map() const { return map_; }
  // With PoseFollowingConfig::occupancy.track_changes: the voxels whose state changed since
  // the last call, by integration or by re-placement (OccupancyMap::take_changes).
  [[nodiscard]] std::vector<occupancy::VoxelKey> take_changes() { return map_.take_changes(); }
  [[nodiscard]] std::size_t frames() const { return frames_.size(); }
  [[nodiscard]] std::size_t frames_integrated() const { return integrated_; }
  [[nodiscard]] std::size_t stored_bytes() const;
  [[nodiscard]] const RebuildStats& total_rebuilds() const { return total_; }
  // Integration time of the frames placed (not of rebuilds).
  [[nodiscard]] double integration_seconds() const { return integration_seconds_; }

  // The same frames integrated from scratch, in order, with the given poses: the reference
  // the map is compared against in tests.
  [[nodiscard]] occupancy::OccupancyMap rebuild_from_scratch(const KeyframePoses& poses) const;

 private:
  [[nodiscard]] occupancy::OccupancyConfig scratch_config() const;
  struct StoredFrame {
    std::vector<unsigned char> depth_lzf;  // subsampled depth, uint16 in kDepthUnitM, LZF
    float max_depth_m = 0.0f;
    std::int64_t keyframe = 0;
    Rigid3d keyframe_from_camera;
    std::optional<Rigid3d> placed_world_from_camera;  // when integrated
  };
  [[nodiscard]] cv::Mat depth_of(const StoredFrame& frame) const;
  [[nodiscard]] Eigen::AlignedBox3d reach(const StoredFrame& frame,
                                          const Rigid3d& world_from_camera) const;
  void integrate(occupancy::OccupancyMap& into, const StoredFrame& frame,
                 const Rigid3d& world_from_camera) const;
  // A re-placement in progress: the frames that reach the moved keyframes' region,
  // integrated again into scratch in order; its blocks replace the map's when all are done.
  struct Rebuild {
    std::vector<Eigen::AlignedBox3d> region;
    std::vector<std::size_t> frames;  // into frames_
    std::size_t done = 0;
    occupancy::OccupancyMap scratch;
    RebuildStats stats;
  };
  // The keyframes that moved beyond the thresholds, placed anew; nullopt when none moved.
  [[nodiscard]] std::optional<Rebuild> start_rebuild(const KeyframePoses& poses, double max_m,
                                                     double max_deg);
  // Integrates up to `budget` more of its frames (0: all); true when none is left.
  bool advance(Rebuild& rebuild, std::size_t budget) const;
  // Swaps the rebuilt region's blocks in.
  RebuildStats complete(Rebuild rebuild);
  // A whole re-placement at once (finish()).
  RebuildStats replace_moved(const KeyframePoses& poses, double max_m, double max_deg);
  void place_settled(const KeyframePoses& poses, std::optional<std::int64_t> newest_keyframe,
                     std::size_t budget);

  PinholeCamera camera_;  // subsampled
  cloud::RayGrid rays_;
  PoseFollowingConfig config_;
  occupancy::OccupancyMap map_;
  std::vector<StoredFrame> frames_;
  std::size_t integrated_ = 0;                        // frames_[0, integrated_) are placed
  std::map<std::int64_t, Rigid3d> placed_keyframes_;  // world_from_keyframe when placed
  std::optional<Rebuild> rebuild_;                    // in progress (max_frames_per_update)
  RebuildStats total_;
  double integration_seconds_ = 0.0;
};

// The share of the voxels known in either map whose state (free, occupied, unknown) is the
// same in both: the agreement of a pose-following map with one built from scratch.
[[nodiscard]] double map_agreement(const occupancy::OccupancyMap& a,
                                   const occupancy::OccupancyMap& b);

// The camera whose pixel (u, v) is pixel (stride u, stride v) of the given one.
[[nodiscard]] PinholeCamera subsampled_camera(const PinholeCamera& camera, int stride);
// Pixel (stride u, stride v) of the image for every (u, v).
[[nodiscard]] cv::Mat subsample(const cv::Mat& image, int stride);

}  // namespace minemap::pipeline
