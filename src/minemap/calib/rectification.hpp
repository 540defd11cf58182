#pragma once
// Stereo rectification from a calibrated pair (OpenCV's Bouguet method): both images are
// warped so that epipolar lines are pixel rows, with one undistorted pinhole camera.

#include <opencv2/core.hpp>
#include <vector>

#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/rigid3.hpp"
#include "minemap/io/camera_config.hpp"

namespace minemap::calib {

// OpenCV's 3x3 K and 1x5 (k1 k2 p1 p2 k3) of a camera, and back.
[[nodiscard]] cv::Mat camera_matrix(const PinholeCamera& camera);
[[nodiscard]] cv::Mat distortion_vector(const PinholeCamera& camera);
[[nodiscard]] PinholeCamera camera_from_opencv(const cv::Mat& camera_matrix,
                                               const cv::Mat& distortion, cv::Size size);
[[nodiscard]] Rigid3d rigid_from_opencv(const cv::Mat& rotation, const cv::Mat& translation);

struct RectificationConfig {
  double alpha = 0.0;  // 0: only valid pixels in the rectified view; 1: every source pixel kept
};

struct StereoRectification {
  PinholeCamera rectified;      // both rectified views (same fx, fy, cy; same cx)
  double baseline_m = 0.0;      // |right_from_left.translation|, along the rectified x axis
  Rigid3d rectified_from_left;  // R1: the rectified left camera has rotated, not moved
  cv::Mat r1, r2, p1, p2, q;    // OpenCV's outputs, for the FileStorage YAML
  cv::Mat left_map1, left_map2, right_map1, right_map2;  // remap tables (CV_16SC2 + CV_16UC1)

  [[nodiscard]] cv::Mat rectify_left(const cv::Mat& image) const;
  [[nodiscard]] cv::Mat rectify_right(const cv::Mat& image) const;
};

// Throws InputError when the two cameras have different image sizes or no baseline.
[[nodiscard]] StereoRectification rectify_stereo(const io::StereoPair& pair,
                                                 const RectificationConfig& config = {});

// Mean |y_left - y_right| [px] of corresponding raw pixels after rectification: 0 for a
// perfect calibration.
[[nodiscard]] double epipolar_error_px(const io::StereoPair& pair,
                                       const StereoRectification& rectification,
                                       const std::vector<cv::Point2f>& left_pixels,
                                       const std::vector<cv::Point2f>& right_pixels);

}  // namespace minemap::calib
