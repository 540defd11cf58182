#include "minemap/cloud/rgb_alignment.hpp"

#include <gtest/gtest.h>

namespace minemap::cloud {
namespace {

// A depth camera looking at a plane z = 2 and an RGB camera 5 cm to its right
// (OAK-D-like), with a horizontal colour ramp over the RGB image's columns.
struct Scene {
  PinholeCamera depth_camera{80, 60, 60.0, 60.0, 39.5, 29.5, {}};
  PinholeCamera rgb_camera{100, 80, 70.0, 70.0, 49.5, 39.5, {0.05, 0.0, 0.0, 0.0, 0.0}};
  Rigid3d rgb_from_depth{Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.05, 0.0, 0.0)};
  cv::Mat depth = cv::Mat(60, 80, CV_32FC1, cv::Scalar(2.0f));
  cv::Mat rgb = make_ramp();
  static cv::Mat make_ramp() {
    cv::Mat image(80, 100, CV_8UC3);
    for (int v = 0; v < 80; ++v) {
      for (int u = 0; u < 100; ++u)
        image.at<cv::Vec3b>(v, u) = cv::Vec3b(0, static_cast<uchar>(v), static_cast<uchar>(2 * u));
    }
    return image;
  }
  RgbAlignment alignment() const { return {RayGrid(depth_camera), rgb_camera, rgb_from_depth}; }
};

TEST(RgbAlignment, ColourComesFromTheProjectedRgbPixel) {
  const Scene s;
  const PointCloud cloud = colorize_from_rgb(s.depth, s.rgb, s.alignment());
  ASSERT_GT(cloud.size(), 1000u);
  for (std::size_t i = 0; i < cloud.size(); i += 97) {
    const Eigen::Vector3d p_rgb = s.rgb_from_depth * cloud.points[i].cast<double>();
    const Eigen::Vector2d pixel = *s.rgb_camera.project(p_rgb);
    EXPECT_EQ(cloud.colors[i].r, static_cast<int>(std::lround(pixel.x())) * 2);
    EXPECT_EQ(cloud.colors[i].g, static_cast<int>(std::lround(pixel.y())));
    EXPECT_FLOAT_EQ(cloud.points[i].z(), 2.0f);  // points stay in the depth frame
  }
}

TEST(RgbAlignment, PointsOutsideTheRgbImageAreDropped) {
  Scene s;
  s.rgb_camera.fx = s.rgb_camera.fy = 20.0;  // wide RGB field of view: sees every point
  const std::size_t all = colorize_from_rgb(s.depth, s.rgb, s.alignment()).size();
  EXPECT_EQ(all, 80u * 60u);
  s.rgb_camera.fx = s.rgb_camera.fy = 300.0;  // narrow RGB field of view
  const std::size_t kept = colorize_from_rgb(s.depth, s.rgb, s.alignment()).size();
  EXPECT_LT(kept, all / 4);
  EXPECT_GT(kept, 0u);
}

TEST(RgbAlignment, RegisteredDepthKeepsTheNearestSurface) {
  Scene s;
  s.depth.at<float>(30, 40) = 1.0f;
  const cv::Mat registered = register_depth_to_rgb(s.depth, s.alignment());
  ASSERT_EQ(registered.size(), cv::Size(100, 80));
  const Eigen::Vector3d near_rgb =
      s.rgb_from_depth * s.depth_camera.unproject(Eigen::Vector2d(40, 30), 1.0);
  const Eigen::Vector2d pixel = *s.rgb_camera.project(near_rgb);
  EXPECT_FLOAT_EQ(registered.at<float>(static_cast<int>(std::lround(pixel.y())),
                                       static_cast<int>(std::lround(pixel.x()))),
                  1.0f);
  EXPECT_FLOAT_EQ(registered.at<float>(40, 50), 2.0f);
}

}  // namespace
}  // namespace minemap::cloud
