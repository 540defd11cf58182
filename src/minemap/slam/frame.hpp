#pragma once
// One RGB-D frame as the tracker sees it: undistorted ORB keypoints with depth from the
// registered depth image and a virtual right-image coordinate (u_right = u - bf / depth),
// plus a grid for finding keypoints near a predicted pixel.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <vector>

#include "minemap/geometry/camera.hpp"
#include "minemap/slam/orb_extractor.hpp"

namespace minemap::slam {

// Airborne dust returns a false near depth and a bright speck on a single pixel, which
// FAST takes for a corner that never repeats. A keypoint is dropped when a pixel next to it
// is much nearer than its neighbourhood's median depth while almost no other pixel of the
// neighbourhood is (a real near surface, e.g. an occluding edge, covers many).
struct DustFilterConfig {
  bool enabled = true;
  int window_radius_px = 3;   // neighbourhood: (2 r + 1)^2 depth pixels
  int core_radius_px = 1;     // where the speck must lie relative to the keypoint
  double near_ratio = 0.8;    // "much nearer": depth < near_ratio x median
  int max_near_pixels = 3;    // isolated: at most this many near pixels in the neighbourhood
  int min_valid_pixels = 10;  // else the neighbourhood says nothing
};

struct RgbdCameraConfig {
  double virtual_baseline_m = 0.08;  // ORB-SLAM's TUM setting (bf = 40 with fx ~ 517)
  double close_depth_factor = 40.0;  // close points: depth < factor * baseline (ORB-SLAM ThDepth)
  double min_depth_m = 0.1;
  double max_depth_m = 8.0;
  // Weight of the virtual-stereo residual relative to the image residuals: 1 for a sensor
  // that exposes depth and colour together (minemap sim, OAK-D). The Kinect of TUM fr1 takes
  // depth up to 17 ms apart from colour, so under fast rotation the depth at a keypoint is
  // less reliable than its pixel position: 0.1 there (kTumStereoWeight, docs/slam.md).
  double stereo_weight = 1.0;
  // A keypoint on an occluding edge (a roadway rib against the wall behind it) is seen on the
  // near side, but its nearest depth pixel lies on either: placed on the far surface, it makes
  // the image motion call for a longer step, and simulated roadways came out 1 % long
  // (docs/slam.md, "Depth at occluding edges"). Such a keypoint keeps no depth (it is used as a
  // monocular observation) when the depths within edge_window_radius_px of it differ by more
  // than edge_depth_jump (relative). 0.05 passes the smooth walls, whose depth changes by
  // under 3 % over the window. Off (0) by default until it is measured on every sequence: it
  // fixes the straight roadway's scale, but on the 111 m loop it left 0.4 % and its Sim(3)
  // APE rose from 0.048 to 0.087 m (`minemap slam --edge-depth-jump 0.05` to try it).
  double edge_depth_jump = 0.0;
  int edge_window_radius_px = 2;
  DustFilterConfig dust_filter;
};

inline constexpr double kTumStereoWeight = 0.1;  // chosen on fr1_rpy

// The virtual-stereo weight a camera calls for: RgbdCameraConfig's 1 when its depth is taken
// with the colour image, kTumStereoWeight when it is not (io::RigConfig::depth_synchronized).
[[nodiscard]] constexpr double stereo_weight_for(bool depth_synchronized) {
  return depth_synchronized ? 1.0 : kTumStereoWeight;
}

// The undistorted pinhole model the whole SLAM works in, with the RGB-D extras.
struct RgbdCamera {
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  double bf = 0.0;             // fx * virtual baseline [px m]
  double close_depth_m = 0.0;  // below this a point is "close" (reliable depth)
  double min_depth_m = 0.1, max_depth_m = 8.0;
  double edge_depth_jump = 0.0;  // RgbdCameraConfig's
  int edge_window_radius_px = 0;
  Eigen::Vector2d min_pixel{0.0, 0.0}, max_pixel{0.0, 0.0};  // undistorted image bounds
  std::vector<double> level_scales;                          // scale_factor^level
  std::vector<double> level_information;                     // 1 / scale^(2 level)
  DustFilterConfig dust_filter;

  static RgbdCamera create(const PinholeCamera& camera, const RgbdCameraConfig& config,
                           const std::vector<double>& level_scales);
  [[nodiscard]] Eigen::Vector2d project(const Eigen::Vector3d& point_camera) const {
    return {fx * point_camera.x() / point_camera.z() + cx,
            fy * point_camera.y() / point_camera.z() + cy};
  }
  [[nodiscard]] Eigen::Vector3d unproject(const Eigen::Vector2d& pixel, double depth_m) const {
    return {(pixel.x() - cx) / fx * depth_m, (pixel.y() - cy) / fy * depth_m, depth_m};
  }
  [[nodiscard]] bool in_image(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= min_pixel.x() && pixel.y() >= min_pixel.y() && pixel.x() < max_pixel.x() &&
           pixel.y() < max_pixel.y();
  }
};

struct Feature {
  Eigen::Vector2d pixel;  // undistorted
  int octave = 0;
  float angle_rad = 0.0f;
  double depth_m = -1.0;       // < 0: no valid depth
  double u_right = -1.0;       // < 0: no virtual stereo observation
  double stereo_weight = 1.0;  // of the u_right residual, see RgbdCameraConfig
  [[nodiscard]] bool has_depth() const { return depth_m > 0.0; }
};

class FeatureGrid {
 public:
  FeatureGrid() = default;
  FeatureGrid(const RgbdCamera& camera, const std::vector<Feature>& features);
  // Indices of features within `radius` px (square window) with octave in [min_level, max_level];
  // a negative max_level means no upper bound.
  [[nodiscard]] std::vector<int> features_in_area(const std::vector<Feature>& features,
                                                  const Eigen::Vector2d& pixel, double radius,
                                                  int min_level, int max_level) const;

 private:
  static constexpr int kColumns = 64, kRows = 48;
  Eigen::Vector2d origin_{0.0, 0.0};
  double cell_width_ = 1.0, cell_height_ = 1.0;
  std::vector<std::vector<int>> cells_;
};

struct Frame {
  std::size_t index = 0;  // position in the input sequence
  double timestamp_s = 0.0;
  std::vector<Feature> features;
  std::vector<Descriptor> descriptors;
  FeatureGrid grid;
  int rejected_on_dust = 0;  // keypoints left out by the dust filter

  [[nodiscard]] std::size_t size() const { return features.size(); }
};

// Whether the depth image around raw pixel (u, v) shows an isolated near speck there
// (DustFilterConfig); false where the filter is disabled or the neighbourhood has too few
// valid depths.
[[nodiscard]] bool on_dust_speck(const cv::Mat& depth_m, int u, int v,
                                 const DustFilterConfig& config);

// Whether the valid depths within radius_px of raw pixel (u, v) differ by more than the
// relative jump (an occluding edge); false for jump <= 0.
[[nodiscard]] bool on_depth_edge(const cv::Mat& depth_m, int u, int v, int radius_px, double jump);

// When the frame's pixels were exposed, relative to its time stamp, and how the camera was
// turning meanwhile (predicted by the motion model). Identity rotations: no correction.
struct ExposureTiming {
  // The camera's turn between the colour and the depth exposure.
  Eigen::Quaterniond depth_from_color = Eigen::Quaterniond::Identity();
  // Rolling shutter: the camera's turn over one frame interval (current_from_last), and the
  // readout time as a fraction of that interval. Row v is exposed at
  // (v - rows / 2) / rows x readout_fraction intervals after the middle row.
  Eigen::Quaterniond turn_per_interval = Eigen::Quaterniond::Identity();
  double readout_fraction = 0.0;
};

// Builds the frame from extracted ORB features and the registered depth image (metres,
// CV_32FC1, 0 = invalid), undistorting keypoints with the colour camera model.
// With a rolling shutter (timing.readout_fraction > 0) each keypoint's ray is turned back
// from its row's exposure to the middle row's, so the frame is one pose in time (the
// rotation-only rolling-shutter model; translation over a readout is neglected).
// The depth of a keypoint is read where its ray, rotated by timing.depth_from_color (the
// camera's turn between the two exposures), meets the depth image. Keypoints on dust specks
// (on_dust_speck) are left out; those on occluding edges (on_depth_edge) keep no depth.
[[nodiscard]] Frame make_frame(std::size_t index, double timestamp_s, const OrbFeatures& orb,
                               const cv::Mat& depth_m, const PinholeCamera& camera,
                               const RgbdCamera& rgbd, const ExposureTiming& timing = {},
                               double stereo_weight = 1.0);

}  // namespace minemap::slam
