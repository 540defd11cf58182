#include "minemap/depth/stereo_depth.hpp"

#include <string>

#include "minemap/core/error.hpp"

namespace minemap::depth {

StereoDepth::StereoDepth(const io::StereoPair& pair, StereoDepthConfig config)
    : rectification_(calib::rectify_stereo(pair, config.rectification)), matcher_(config.matcher) {}

StereoDepth::Frame StereoDepth::compute(const cv::Mat& left, const cv::Mat& right) {
  const cv::Size expected(rectification_.rectified.width, rectification_.rectified.height);
  if (left.size() != expected || right.size() != expected) {
    throw InputError("stereo depth: images are " + std::to_string(left.cols) + "x" +
                     std::to_string(left.rows) + " and " + std::to_string(right.cols) + "x" +
                     std::to_string(right.rows) + ", the calibration is for " +
                     std::to_string(expected.width) + "x" + std::to_string(expected.height));
  }
  Frame frame;
  frame.left_rectified = rectification_.rectify_left(left);
  const cv::Mat right_rectified = rectification_.rectify_right(right);
  frame.disparity_px = matcher_.disparity(frame.left_rectified, right_rectified);
  frame.depth_m = disparity_to_depth(frame.disparity_px, rectification_.rectified.fx,
                                     rectification_.baseline_m);
  return frame;
}

}  // namespace minemap::depth
