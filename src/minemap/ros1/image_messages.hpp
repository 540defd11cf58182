#pragma once
// sensor_msgs/Image and CameraInfo to and from the library's images and cameras, and ROS time
// to seconds. The encodings read: colour rgb8, bgr8, mono8; depth 16UC1 (millimetres, as
// RealSense and OAK drivers publish) and 32FC1 (metres, NaN where invalid, as TUM's bags).

#include <ros/time.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include <opencv2/core.hpp>
#include <string>

#include "minemap/geometry/camera.hpp"

namespace minemap::ros1 {

inline constexpr const char* kColorEncodings = "rgb8, bgr8, mono8";
inline constexpr const char* kDepthEncodings = "16UC1 (mm), 32FC1 (m)";

// CV_8UC3 BGR. Throws InputError("<where>: ...") for another encoding or a malformed message.
[[nodiscard]] cv::Mat color_from_message(const sensor_msgs::Image& image, const std::string& where);
// CV_32FC1 metres, 0 where invalid (0, NaN, infinite or negative).
[[nodiscard]] cv::Mat depth_from_message(const sensor_msgs::Image& image, const std::string& where);

// bgr: CV_8UC3 BGR, written as rgb8 (TUM's bags). depth_m: CV_32FC1 metres, written as 32FC1
// (0 -> NaN, as TUM) or as 16UC1 millimetres (rounded; beyond 65.535 m or invalid -> 0).
[[nodiscard]] sensor_msgs::Image rgb8_message(const cv::Mat& bgr);
[[nodiscard]] sensor_msgs::Image depth_message(const cv::Mat& depth_m, bool millimetres);

// The camera of a CameraInfo: K, image size and plumb_bob / rational_polynomial distortion's
// first five coefficients (k1 k2 p1 p2 k3). Throws InputError naming where for an
// uncalibrated (fx = 0) or unknown model.
[[nodiscard]] PinholeCamera camera_from_info(const sensor_msgs::CameraInfo& info,
                                             const std::string& where);
[[nodiscard]] sensor_msgs::CameraInfo info_from_camera(const PinholeCamera& camera);

// Exactly the double a TUM list gives for the same decimal stamp: ROS time is written as
// "sec.nsec" and parsed, so a bag made from a folder yields the folder's time stamps bit for
// bit (and with them the same trajectory).
[[nodiscard]] double seconds(const ros::Time& time);
// The nearest ROS time to a stamp in seconds (nanoseconds rounded from its decimal form).
[[nodiscard]] ros::Time ros_time(double seconds);
// "sec.nsec", trailing zeros of the nanoseconds cut to at least 6 digits (TUM's file names).
[[nodiscard]] std::string stamp_text(const ros::Time& time);

}  // namespace minemap::ros1
