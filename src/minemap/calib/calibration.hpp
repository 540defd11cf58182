#pragma once
// Mono, stereo and RGB-D calibration from board views: per-view board pose, global
// refinement of intrinsics, distortion and extrinsics (OpenCV), K trials on resampled view
// subsets with the lowest error kept, and per-camera acceptance thresholds (seed, sec. 3.1).

#include <optional>
#include <string>
#include <vector>

#include "minemap/calib/board.hpp"
#include "minemap/calib/detection.hpp"
#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/rigid3.hpp"
#include "minemap/io/camera_config.hpp"

namespace minemap::calib {

struct CalibrationConfig {
  int trials = 4;                          // seed: four trials, the lowest error kept
  double subset_fraction = 0.8;            // views per resampled trial (trial 0 uses all)
  unsigned seed = 1;                       // of the view resampling
  int min_views = 3;                       // usable views per camera, and pairs per extrinsic
  double left_right_threshold_px = 1.111;  // seed: left and right cameras (and mono)
  double rgb_threshold_px = 3.0;           // seed: RGB camera
  bool fix_k3 = false;                     // fewer views: k3 is poorly constrained
};

// One image's residuals under the kept calibration (board pose solved from its corners).
struct ViewResidual {
  std::string name;
  int corners = 0;
  double rms_px = 0.0;
  std::vector<cv::Point2f> detected;
  std::vector<cv::Point2f> reprojected;
};

struct CameraCalibration {
  std::string label;  // "camera", "left", "right", "rgb"
  PinholeCamera camera;
  double rms_px = 0.0;  // over every corner of every usable view
  double threshold_px = 0.0;
  int kept_trial = 0;
  std::vector<double> trial_rms_px;  // each trial's error on all usable views
  std::vector<ViewResidual> views;   // usable views only
  [[nodiscard]] bool passed() const { return rms_px <= threshold_px; }
};

// b_from_a between two calibrated cameras from the views both saw (intrinsics fixed).
struct Extrinsic {
  std::string from, to;
  Rigid3d to_from_from;
  double rms_px = 0.0;  // of cv::stereoCalibrate
  int pairs = 0;
  double epipolar_error_px = 0.0;  // mean |dy| of common corners after rectification
};

struct CalibrationResult {
  std::vector<CameraCalibration> cameras;
  std::optional<Extrinsic> right_from_left;
  std::optional<Extrinsic> rgb_from_left;

  [[nodiscard]] bool passed() const;
  // Mono: the camera as depth camera. Stereo: left as depth camera plus the pair. RGB-D: plus
  // the RGB camera with rgb_from_depth = rgb_from_left.
  [[nodiscard]] io::RigConfig rig() const;
};

// One entry per image (nullopt: no board found there), in the same order for every camera.
using ViewList = std::vector<std::optional<BoardView>>;

// Throws InputError when fewer than min_views views (or pairs) are usable.
[[nodiscard]] CalibrationResult calibrate_mono(const Board& board, const ViewList& views,
                                               cv::Size image_size,
                                               const CalibrationConfig& config);
[[nodiscard]] CalibrationResult calibrate_stereo(const Board& board, const ViewList& left,
                                                 const ViewList& right, cv::Size left_size,
                                                 cv::Size right_size,
                                                 const CalibrationConfig& config);
[[nodiscard]] CalibrationResult calibrate_rgbd(const Board& board, const ViewList& left,
                                               const ViewList& right, const ViewList& rgb,
                                               cv::Size left_size, cv::Size right_size,
                                               cv::Size rgb_size, const CalibrationConfig& config);

}  // namespace minemap::calib
