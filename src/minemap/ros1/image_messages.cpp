#include "minemap/ros1/image_messages.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "minemap/core/error.hpp"

namespace minemap::ros1 {

namespace {

// The message's pixels as a Mat over its buffer (no copy), after checking its size and layout.
cv::Mat view(const sensor_msgs::Image& image, int type, const std::string& where) {
  const std::size_t pixel_bytes = CV_ELEM_SIZE(type);
  if (image.width == 0 || image.height == 0) {
    throw InputError(where + ": empty image (" + std::to_string(image.width) + "x" +
                     std::to_string(image.height) + ")");
  }
  if (image.step < image.width * pixel_bytes ||
      image.data.size() < static_cast<std::size_t>(image.step) * image.height) {
    throw InputError(where + ": " + image.encoding + " image " + std::to_string(image.width) + "x" +
                     std::to_string(image.height) + " with step " + std::to_string(image.step) +
                     " holds " + std::to_string(image.data.size()) + " bytes, too few");
  }
  if (pixel_bytes > 1 && image.is_bigendian) {
    throw InputError(where + ": big-endian " + image.encoding + " images are not read");
  }
  // The buffer is only read: the Mat is copied or converted before the message goes.
  auto* data = const_cast<std::uint8_t*>(image.data.data());
  return cv::Mat(static_cast<int>(image.height), static_cast<int>(image.width), type, data,
                 image.step);
}

sensor_msgs::Image message_of(const cv::Mat& pixels, const std::string& encoding) {
  sensor_msgs::Image m;
  m.height = static_cast<std::uint32_t>(pixels.rows);
  m.width = static_cast<std::uint32_t>(pixels.cols);
  m.encoding = encoding;
  m.is_bigendian = 0;
  m.step = static_cast<std::uint32_t>(pixels.cols * pixels.elemSize());
  m.data.resize(static_cast<std::size_t>(m.step) * m.height);
  cv::Mat target(pixels.rows, pixels.cols, pixels.type(), m.data.data(), m.step);
  pixels.copyTo(target);
  return m;
}

}  // namespace

cv::Mat color_from_message(const sensor_msgs::Image& image, const std::string& where) {
  cv::Mat bgr;
  if (image.encoding == "rgb8") {
    cv::cvtColor(view(image, CV_8UC3, where), bgr, cv::COLOR_RGB2BGR);
  } else if (image.encoding == "bgr8") {
    bgr = view(image, CV_8UC3, where).clone();
  } else if (image.encoding == "mono8") {
    cv::cvtColor(view(image, CV_8UC1, where), bgr, cv::COLOR_GRAY2BGR);
  } else {
    throw InputError(where + ": colour encoding '" + image.encoding + "' is not one of " +
                     kColorEncodings);
  }
  return bgr;
}

cv::Mat depth_from_message(const sensor_msgs::Image& image, const std::string& where) {
  cv::Mat depth_m;
  if (image.encoding == "16UC1") {
    view(image, CV_16UC1, where).convertTo(depth_m, CV_32FC1, 0.001);
  } else if (image.encoding == "32FC1") {
    depth_m = view(image, CV_32FC1, where).clone();
    depth_m.forEach<float>([](float& d, const int*) {
      if (!std::isfinite(d) || d < 0.0f) d = 0.0f;
    });
  } else {
    throw InputError(where + ": depth encoding '" + image.encoding + "' is not one of " +
                     kDepthEncodings);
  }
  return depth_m;
}

sensor_msgs::Image rgb8_message(const cv::Mat& bgr) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return message_of(rgb, "rgb8");
}

sensor_msgs::Image depth_message(const cv::Mat& depth_m, bool millimetres) {
  if (millimetres) {
    cv::Mat mm(depth_m.size(), CV_16UC1);
    for (int r = 0; r < depth_m.rows; ++r) {
      for (int c = 0; c < depth_m.cols; ++c) {
        const double v = std::round(static_cast<double>(depth_m.at<float>(r, c)) * 1000.0);
        mm.at<std::uint16_t>(r, c) =
            std::isfinite(v) && v > 0.0 && v <= 65535.0 ? static_cast<std::uint16_t>(v) : 0;
      }
    }
    return message_of(mm, "16UC1");
  }
  cv::Mat metres = depth_m.clone();
  metres.forEach<float>([](float& d, const int*) {
    if (!(d > 0.0f)) d = std::numeric_limits<float>::quiet_NaN();
  });
  return message_of(metres, "32FC1");
}

PinholeCamera camera_from_info(const sensor_msgs::CameraInfo& info, const std::string& where) {
  PinholeCamera camera;
  camera.width = static_cast<int>(info.width);
  camera.height = static_cast<int>(info.height);
  camera.fx = info.K[0];
  camera.cx = info.K[2];
  camera.fy = info.K[4];
  camera.cy = info.K[5];
  if (camera.fx <= 0.0 || camera.fy <= 0.0) {
    throw InputError(where + ": uncalibrated CameraInfo (K has fx " + std::to_string(camera.fx) +
                     ", fy " + std::to_string(camera.fy) + "); give the camera with --camera");
  }
  const std::string& model = info.distortion_model;
  if (!info.D.empty() && model != "plumb_bob" && model != "rational_polynomial") {
    throw InputError(where + ": distortion model '" + model +
                     "' is not read (plumb_bob, rational_polynomial); give --camera");
  }
  const auto d = [&](std::size_t i) { return i < info.D.size() ? info.D[i] : 0.0; };
  camera.distortion = {d(0), d(1), d(2), d(3), d(4)};
  camera.validate();
  return camera;
}

sensor_msgs::CameraInfo info_from_camera(const PinholeCamera& camera) {
  sensor_msgs::CameraInfo info;
  info.width = static_cast<std::uint32_t>(camera.width);
  info.height = static_cast<std::uint32_t>(camera.height);
  info.distortion_model = "plumb_bob";
  const Distortion& d = camera.distortion;
  info.D = {d.k1, d.k2, d.p1, d.p2, d.k3};
  info.K = {camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0};
  info.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info.P = {camera.fx, 0.0, camera.cx, 0.0, 0.0, camera.fy, camera.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return info;
}

double seconds(const ros::Time& time) {
  char text[32];
  const int n = std::snprintf(text, sizeof text, "%u.%09u", time.sec, time.nsec);
  double value = 0.0;
  std::from_chars(text, text + n, value);
  return value;
}

ros::Time ros_time(double value) {
  // The shortest decimal that reads back as value: the stamp as a TUM list wrote it.
  char text[64];
  const auto [end, error] =
      std::to_chars(text, text + sizeof text, value, std::chars_format::fixed);
  const std::string_view decimal(text, error == std::errc() ? end - text : 0);
  const std::size_t point = decimal.find('.');
  const std::string_view whole = decimal.substr(0, point);
  const std::string_view fraction =
      point == std::string_view::npos ? std::string_view() : decimal.substr(point + 1);
  if (value < 0.0 || decimal.empty() || fraction.size() > 9) {
    const double floor_s = std::floor(value);
    return ros::Time(static_cast<std::uint32_t>(floor_s),
                     static_cast<std::uint32_t>(std::llround((value - floor_s) * 1e9)));
  }
  std::uint32_t sec = 0, nsec = 0;
  std::from_chars(whole.data(), whole.data() + whole.size(), sec);
  std::string nanoseconds(fraction);
  nanoseconds.resize(9, '0');
  std::from_chars(nanoseconds.data(), nanoseconds.data() + 9, nsec);
  return ros::Time(sec, nsec);
}

std::string stamp_text(const ros::Time& time) {
  char text[32];
  std::snprintf(text, sizeof text, "%u.%09u", time.sec, time.nsec);
  std::string s(text);
  while (s.size() > s.find('.') + 7 && s.back() == '0') s.pop_back();
  return s;
}

}  // namespace minemap::ros1
