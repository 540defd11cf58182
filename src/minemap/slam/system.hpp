#pragma once
// The RGB-D SLAM system: one call per frame, in order. Single-threaded and deterministic:
// extraction -> tracking -> (keyframe) local mapping, every frame processed.

#include <opencv2/core.hpp>
#include <vector>

#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/point_cloud.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/slam/frame.hpp"
#include "minemap/slam/local_mapping.hpp"
#include "minemap/slam/map_store.hpp"
#include "minemap/slam/orb_extractor.hpp"
#include "minemap/slam/tracking.hpp"

namespace minemap::slam {

struct SlamConfig {
  OrbConfig orb;
  RgbdCameraConfig rgbd;
  TrackingConfig tracking;
  LocalMappingConfig local_mapping;
  int min_initial_depth_features = 500;  // ORB-SLAM's stereo/RGB-D initialization
  bool compensate_depth_delay = true;
  // Contrast normalization (CLAHE) of frames whose mean grey level is below this (0: never,
  // 256: every frame). Off by default: it did not help on the sequences measured (docs/slam.md).
  double clahe_below_mean = 0.0;
  double clahe_clip_limit = 2.0;
  int clahe_tiles = 8;
};

struct FrameReport {
  std::size_t index = 0;
  double timestamp_s = 0.0;
  TrackingState state = TrackingState::kNotInitialized;
  int features = 0;
  int features_with_depth = 0;
  int dust_specks = 0;       // pixels painted out before extraction (dust_filter.hpp)
  int rejected_on_dust = 0;  // keypoints left out next to a remaining speck
  bool contrast_normalized = false;
  int inliers = 0;
  KeyFrameId new_keyframe = kNoId;  // made from this frame
  StageTimes times;
  double total_ms = 0.0;
};

class SlamSystem {
 public:
  // camera: the colour camera (its distortion is removed from keypoints).
  SlamSystem(const PinholeCamera& camera, SlamConfig config = {});

  // rgb: CV_8UC3 BGR (or CV_8UC1 gray); depth_m: CV_32FC1 metres registered to it,
  // 0 = invalid. The depth image's own stamp is used to undo the camera's rotation
  // between the two exposures (predicted by the motion model).
  FrameReport process(const io::RgbdFrame& input);

  // Every frame with a pose (tracked or relocalized), expressed through its reference
  // keyframe so that later keyframe corrections carry over.
  [[nodiscard]] Trajectory trajectory() const;
  [[nodiscard]] Trajectory keyframe_trajectory() const;
  [[nodiscard]] PointCloud sparse_map() const;
  [[nodiscard]] const MapStore& map() const { return map_; }
  [[nodiscard]] const std::vector<FrameReport>& reports() const { return reports_; }

 private:
  struct FramePose {
    double timestamp_s;
    KeyFrameId reference;
    Rigid3d keyframe_from_camera;
  };
  void initialize(Frame frame, FrameReport& report);
  [[nodiscard]] Eigen::Quaterniond depth_from_color(const io::RgbdFrame& input) const;

  PinholeCamera camera_;
  SlamConfig config_;
  OrbExtractor extractor_;
  RgbdCamera rgbd_;
  MapStore map_;
  Tracker tracker_;
  LocalMapper mapper_;
  std::vector<FrameReport> reports_;
  std::vector<FramePose> poses_;
};

}  // namespace minemap::slam
