#pragma once
// Raw stereo images to depth in the rectified left camera: rectify, match, convert.

#include <opencv2/core.hpp>

#include "minemap/calib/rectification.hpp"
#include "minemap/depth/stereo_matcher.hpp"
#include "minemap/io/camera_config.hpp"

namespace minemap::depth {

struct StereoDepthConfig {
  calib::RectificationConfig rectification;
  StereoMatcherConfig matcher;
};

class StereoDepth {
 public:
  // Throws InputError when the pair cannot be rectified.
  StereoDepth(const io::StereoPair& pair, StereoDepthConfig config);

  struct Frame {
    cv::Mat left_rectified;  // as given (grey or colour)
    cv::Mat disparity_px;    // CV_32FC1, 0 = invalid
    cv::Mat depth_m;         // CV_32FC1, 0 = invalid
  };
  // Raw (unrectified) images of the calibrated size.
  [[nodiscard]] Frame compute(const cv::Mat& left, const cv::Mat& right);

  // The camera the depth image is in, and where it sits relative to the raw left camera.
  [[nodiscard]] const PinholeCamera& depth_camera() const { return rectification_.rectified; }
  [[nodiscard]] Rigid3d rectified_from_left() const { return rectification_.rectified_from_left; }
  [[nodiscard]] double baseline_m() const { return rectification_.baseline_m; }

 private:
  calib::StereoRectification rectification_;
  StereoMatcher matcher_;
};

}  // namespace minemap::depth
