#include "minemap/calib/rectification.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "minemap/core/error.hpp"

namespace minemap::calib {

cv::Mat camera_matrix(const PinholeCamera& camera) {
  return (cv::Mat_<double>(3, 3) << camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0,
          1.0);
}

cv::Mat distortion_vector(const PinholeCamera& camera) {
  const Distortion& d = camera.distortion;
  return (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
}

PinholeCamera camera_from_opencv(const cv::Mat& camera_matrix, const cv::Mat& distortion,
                                 cv::Size size) {
  cv::Mat k, d;
  camera_matrix.convertTo(k, CV_64F);
  distortion.reshape(1, 1).convertTo(d, CV_64F);
  PinholeCamera camera;
  camera.width = size.width;
  camera.height = size.height;
  camera.fx = k.at<double>(0, 0);
  camera.fy = k.at<double>(1, 1);
  camera.cx = k.at<double>(0, 2);
  camera.cy = k.at<double>(1, 2);
  auto coefficient = [&](int i) { return i < d.cols ? d.at<double>(0, i) : 0.0; };
  camera.distortion = {coefficient(0), coefficient(1), coefficient(2), coefficient(3),
                       coefficient(4)};
  return camera;
}

Rigid3d rigid_from_opencv(const cv::Mat& rotation, const cv::Mat& translation) {
  cv::Mat r;
  if (rotation.total() == 3) {
    cv::Rodrigues(rotation, r);
  } else {
    rotation.convertTo(r, CV_64F);
  }
  Eigen::Matrix3d rotation_matrix;
  cv::cv2eigen(r, rotation_matrix);
  cv::Mat t;
  translation.reshape(1, 3).convertTo(t, CV_64F);
  return Rigid3d(Eigen::Quaterniond(rotation_matrix),
                 Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2)));
}

cv::Mat StereoRectification::rectify_left(const cv::Mat& image) const {
  cv::Mat out;
  cv::remap(image, out, left_map1, left_map2, cv::INTER_LINEAR);
  return out;
}

cv::Mat StereoRectification::rectify_right(const cv::Mat& image) const {
  cv::Mat out;
  cv::remap(image, out, right_map1, right_map2, cv::INTER_LINEAR);
  return out;
}

StereoRectification rectify_stereo(const io::StereoPair& pair, const RectificationConfig& config) {
  if (pair.left.width != pair.right.width || pair.left.height != pair.right.height) {
    throw InputError("stereo pair: left is " + std::to_string(pair.left.width) + "x" +
                     std::to_string(pair.left.height) + ", right is " +
                     std::to_string(pair.right.width) + "x" + std::to_string(pair.right.height) +
                     "; rectification needs equal sizes");
  }
  if (!(pair.right_from_left.translation().norm() > 0.0))
    throw InputError("stereo pair: the baseline is zero");
  const cv::Size size(pair.left.width, pair.left.height);
  cv::Mat rotation, translation;
  cv::eigen2cv(pair.right_from_left.rotation_matrix(), rotation);
  cv::eigen2cv(Eigen::Vector3d(pair.right_from_left.translation()), translation);
  StereoRectification r;
  const cv::Mat k_left = camera_matrix(pair.left), k_right = camera_matrix(pair.right);
  const cv::Mat d_left = distortion_vector(pair.left), d_right = distortion_vector(pair.right);
  cv::stereoRectify(k_left, d_left, k_right, d_right, size, rotation, translation, r.r1, r.r2, r.p1,
                    r.p2, r.q, cv::CALIB_ZERO_DISPARITY, config.alpha, size);
  r.rectified.width = size.width;
  r.rectified.height = size.height;
  r.rectified.fx = r.p1.at<double>(0, 0);
  r.rectified.fy = r.p1.at<double>(1, 1);
  r.rectified.cx = r.p1.at<double>(0, 2);
  r.rectified.cy = r.p1.at<double>(1, 2);
  r.baseline_m = std::abs(r.p2.at<double>(0, 3) / r.p2.at<double>(0, 0));
  r.rectified_from_left = rigid_from_opencv(r.r1, cv::Mat::zeros(3, 1, CV_64F));
  cv::initUndistortRectifyMap(k_left, d_left, r.r1, r.p1, size, CV_16SC2, r.left_map1, r.left_map2);
  cv::initUndistortRectifyMap(k_right, d_right, r.r2, r.p2, size, CV_16SC2, r.right_map1,
                              r.right_map2);
  return r;
}

double epipolar_error_px(const io::StereoPair& pair, const StereoRectification& rectification,
                         const std::vector<cv::Point2f>& left_pixels,
                         const std::vector<cv::Point2f>& right_pixels) {
  if (left_pixels.empty() || left_pixels.size() != right_pixels.size()) return 0.0;
  std::vector<cv::Point2f> left, right;
  cv::undistortPoints(left_pixels, left, camera_matrix(pair.left), distortion_vector(pair.left),
                      rectification.r1, rectification.p1);
  cv::undistortPoints(right_pixels, right, camera_matrix(pair.right), distortion_vector(pair.right),
                      rectification.r2, rectification.p2);
  double sum = 0.0;
  for (std::size_t i = 0; i < left.size(); ++i) sum += std::abs(left[i].y - right[i].y);
  return sum / static_cast<double>(left.size());
}

}  // namespace minemap::calib
