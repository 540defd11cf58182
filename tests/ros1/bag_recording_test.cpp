// The rosbag reader on small bags written here: encodings, association by stamp, the camera
// from CameraInfo, and the errors that name the bag and topic.

#include "minemap/ros1/bag_recording.hpp"

#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include <cmath>
#include <fstream>
#include <opencv2/core.hpp>

#include "minemap/core/error.hpp"
#include "minemap/ros1/image_messages.hpp"
#include "support/test_data.hpp"

namespace minemap::ros1 {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 8, kHeight = 6;

sensor_msgs::Image image(const std::string& encoding, int type, double stamp_s) {
  cv::Mat pixels(kHeight, kWidth, type);
  cv::randu(pixels, 0, 200);
  sensor_msgs::Image m;
  m.header.stamp = ros_time(stamp_s);
  m.height = kHeight;
  m.width = kWidth;
  m.encoding = encoding;
  m.step = static_cast<std::uint32_t>(kWidth * pixels.elemSize());
  m.data.assign(pixels.datastart, pixels.dataend);
  return m;
}

struct SmallBag {
  std::string rgb_encoding = "rgb8";
  std::string depth_encoding = "16UC1";
  int frames = 5;
  double depth_offset_s = 0.004;
  bool camera_info = true;
};

fs::path write_bag(const fs::path& file, const SmallBag& spec) {
  rosbag::Bag bag(file.string(), rosbag::bagmode::Write);
  const BagTopics topics;
  for (int i = 0; i < spec.frames; ++i) {
    const double t = 100.0 + i / 30.0;
    const int rgb_type = spec.rgb_encoding == "mono8" ? CV_8UC1 : CV_8UC3;
    const sensor_msgs::Image rgb = image(spec.rgb_encoding, rgb_type, t);
    const int depth_type = spec.depth_encoding == "32FC1" ? CV_32FC1 : CV_16UC1;
    const sensor_msgs::Image depth =
        image(spec.depth_encoding, depth_type, t + spec.depth_offset_s);
    bag.write(topics.rgb, rgb.header.stamp, rgb);
    bag.write(topics.depth, depth.header.stamp, depth);
    if (spec.camera_info) {
      PinholeCamera c;
      c.width = kWidth;
      c.height = kHeight;
      c.fx = c.fy = 10.0;
      c.cx = 3.5;
      c.cy = 2.5;
      sensor_msgs::CameraInfo info = info_from_camera(c);
      info.header = rgb.header;
      bag.write(topics.camera_info, rgb.header.stamp, info);
    }
  }
  bag.close();
  return file;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(BagRecording, ReadsTumEncodingsAndAssociatesByStamp) {
  const fs::path bag = write_bag(test::scratch_dir() / "a.bag", {"rgb8", "32FC1"});
  const auto recording = BagRecording::open(bag);
  ASSERT_EQ(recording->size(), 5u);
  EXPECT_EQ(recording->depth_encoding(), "32FC1");
  const io::RgbdFrame f = recording->load(2);
  EXPECT_NEAR(f.timestamp_s, 100.0 + 2 / 30.0, 1e-9);  // ROS time: nanoseconds
  EXPECT_NEAR(f.depth_timestamp_s - f.timestamp_s, 0.004, 1e-9);
  ASSERT_EQ(f.rgb.type(), CV_8UC3);
  ASSERT_EQ(f.depth_m.type(), CV_32FC1);
  EXPECT_EQ(recording->camera().depth_camera.fx, 10.0);
  EXPECT_EQ(recording->camera().depth_scale, 5000.0);
}

TEST(BagRecording, ConvertsColourAndDepthEncodings) {
  for (const std::string rgb : {"rgb8", "bgr8", "mono8"}) {
    const fs::path bag = write_bag(test::scratch_dir() / (rgb + ".bag"), {rgb, "16UC1"});
    const auto recording = BagRecording::open(bag);
    const io::RgbdFrame f = recording->load(0);
    EXPECT_EQ(f.rgb.type(), CV_8UC3) << rgb;
    EXPECT_EQ(recording->camera().depth_scale, 1000.0);
    // Depth in millimetres to metres; 16-bit 0 stays 0 (no reading).
    EXPECT_GE(f.depth_m.at<float>(0, 0), 0.0f);
    EXPECT_LT(f.depth_m.at<float>(0, 0), 0.2f);
  }
  sensor_msgs::Image bgr = image("bgr8", CV_8UC3, 1.0);
  sensor_msgs::Image rgb = bgr;
  rgb.encoding = "rgb8";
  const cv::Mat from_bgr = color_from_message(bgr, "x");
  const cv::Mat from_rgb = color_from_message(rgb, "x");
  EXPECT_EQ(from_bgr.at<cv::Vec3b>(1, 1)[0], from_rgb.at<cv::Vec3b>(1, 1)[2]);
  EXPECT_EQ(from_bgr.at<cv::Vec3b>(1, 1)[0], bgr.data[(1 * kWidth + 1) * 3]);
  sensor_msgs::Image mm = image("16UC1", CV_16UC1, 1.0);
  const std::uint16_t raw = static_cast<std::uint16_t>(mm.data[0] | (mm.data[1] << 8));
  EXPECT_FLOAT_EQ(depth_from_message(mm, "x").at<float>(0, 0), raw * 0.001f);
  sensor_msgs::Image metres = depth_message(cv::Mat(2, 2, CV_32FC1, cv::Scalar(0.0f)), false);
  EXPECT_EQ(depth_from_message(metres, "x").at<float>(0, 0), 0.0f);  // NaN -> 0
}

TEST(BagRecording, TumStampsRoundTripBitForBit) {
  for (const double t : {1305031102.175304, 1305031102.160407, 1305031128.747363, 0.5}) {
    EXPECT_EQ(seconds(ros_time(t)), t);
  }
  EXPECT_EQ(ros_time(1305031102.175304).nsec, 175304000u);
  EXPECT_EQ(stamp_text(ros_time(1305031102.175304)), "1305031102.175304");
}

TEST(BagRecording, UnknownEncodingNamesBagAndTopic) {
  const fs::path bag = write_bag(test::scratch_dir() / "yuv.bag", {"yuv422", "16UC1"});
  const std::string e = error_of([&] { (void)BagRecording::open(bag); });
  EXPECT_NE(e.find(bag.string()), std::string::npos) << e;
  EXPECT_NE(e.find("/camera/rgb/image_color"), std::string::npos) << e;
  EXPECT_NE(e.find("yuv422"), std::string::npos) << e;
  const fs::path depth = write_bag(test::scratch_dir() / "d.bag", {"rgb8", "8UC1"});
  EXPECT_NE(error_of([&] { (void)BagRecording::open(depth); }).find("/camera/depth/image at "),
            std::string::npos);
}

TEST(BagRecording, MissingTopicsNameBagAndTopic) {
  const fs::path bag = write_bag(test::scratch_dir() / "a.bag", {"rgb8", "16UC1", 3, 0.0, false});
  BagRecordingConfig c;
  c.topics.rgb = "/oak/rgb/image_raw";
  const std::string e = error_of([&] { (void)BagRecording::open(bag, c); });
  EXPECT_NE(e.find(bag.string() + ": /oak/rgb/image_raw: no such topic"), std::string::npos) << e;
  EXPECT_NE(e.find("/camera/depth/image (sensor_msgs/Image)"), std::string::npos) << e;
  const auto recording = BagRecording::open(bag);
  const std::string info = error_of([&] { (void)recording->camera(); });
  EXPECT_NE(info.find(bag.string() + ": /camera/rgb/camera_info"), std::string::npos) << info;
}

TEST(BagRecording, NoAssociationIsAnError) {
  const fs::path bag = write_bag(test::scratch_dir() / "a.bag", {"rgb8", "16UC1", 3, 0.5});
  EXPECT_NE(error_of([&] { (void)BagRecording::open(bag); }).find("associate"), std::string::npos);
}

std::string copy_bytes(const fs::path& from, std::size_t keep) {
  std::ifstream in(from, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return bytes.substr(0, std::min(keep, bytes.size()));
}

TEST(BagRecording, TruncatedAndUnindexedBagsAreRefused) {
  const fs::path dir = test::scratch_dir();
  const fs::path bag = write_bag(dir / "whole.bag", {});
  const std::string bytes = copy_bytes(bag, fs::file_size(bag));
  // Cut in the middle: the index at the end is gone.
  const fs::path cut = dir / "cut.bag";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  std::string e = error_of([&] { (void)BagRecording::open(cut); });
  EXPECT_EQ(e.rfind(cut.string() + ": ", 0), 0u) << e;
  // A recorder killed before closing: the header's index position is still 0.
  std::string unindexed = bytes;
  const std::size_t field = unindexed.find("index_pos=");
  ASSERT_NE(field, std::string::npos);
  for (std::size_t i = 0; i < 8; ++i) unindexed[field + 10 + i] = '\0';
  const fs::path open_ended = dir / "unindexed.bag";
  std::ofstream(open_ended, std::ios::binary) << unindexed;
  e = error_of([&] { (void)BagRecording::open(open_ended); });
  EXPECT_NE(e.find(open_ended.string() + ": unindexed bag"), std::string::npos) << e;
  const fs::path empty = dir / "empty.bag";
  std::ofstream(empty, std::ios::binary) << "";
  EXPECT_EQ(error_of([&] { (void)BagRecording::open(empty); }).rfind(empty.string(), 0), 0u);
}

}  // namespace
}  // namespace minemap::ros1
