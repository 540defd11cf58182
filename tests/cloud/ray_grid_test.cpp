#include "minemap/cloud/ray_grid.hpp"

#include <gtest/gtest.h>

#include "minemap/core/error.hpp"

namespace minemap::cloud {
namespace {

TEST(Backprojection, FrontoParallelPlaneWithoutDistortion) {
  const PinholeCamera camera{64, 48, 50.0, 55.0, 31.5, 23.5, {}};
  cv::Mat depth(48, 64, CV_32FC1, cv::Scalar(2.0f));
  depth.at<float>(0, 0) = 0.0f;                                     // no return
  depth.at<float>(1, 0) = std::numeric_limits<float>::quiet_NaN();  // invalid
  const PointCloud cloud = backproject(depth, RayGrid(camera));
  ASSERT_EQ(cloud.size(), 64u * 48u - 2u);
  for (const auto& p : cloud.points) EXPECT_FLOAT_EQ(p.z(), 2.0f);
  // Row 0 keeps u = 1..63, so index 63 is pixel (u=1, v=1).
  const Eigen::Vector3f p = cloud.points[63];
  EXPECT_NEAR(p.x(), (1 - 31.5) / 50.0 * 2.0, 1e-6);
  EXPECT_NEAR(p.y(), (1 - 23.5) / 55.0 * 2.0, 1e-6);
}

TEST(Backprojection, DistortedPointsReprojectToTheirPixels) {
  const PinholeCamera camera{
      640, 480, 517.3, 516.5, 318.6, 255.3, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633}};
  cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(1.5f));
  const PointCloud cloud = backproject(depth, RayGrid(camera), {0.0f, 10.0f, 16});
  ASSERT_EQ(cloud.size(), 40u * 30u);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const int u = static_cast<int>(i % 40) * 16, v = static_cast<int>(i / 40) * 16;
    const auto pixel = camera.project(cloud.points[i].cast<double>());
    ASSERT_TRUE(pixel.has_value());
    EXPECT_LT((*pixel - Eigen::Vector2d(u, v)).norm(), 2e-3) << u << "," << v;
  }
}

TEST(Backprojection, RangeLimitsAndColour) {
  const PinholeCamera camera{4, 2, 2.0, 2.0, 1.5, 0.5, {}};
  cv::Mat depth = (cv::Mat_<float>(2, 4) << 0.05f, 1.0f, 2.0f, 9.0f, 3.0f, 4.0f, 5.0f, 6.0f);
  cv::Mat rgb(2, 4, CV_8UC3, cv::Scalar(30, 20, 10));  // BGR
  const PointCloud cloud = backproject_colored(depth, rgb, RayGrid(camera), {0.1f, 5.0f, 1});
  ASSERT_EQ(cloud.size(), 5u);  // 0.05 below min, 9 and 6 above max
  EXPECT_EQ(cloud.colors[0], (Rgb8{10, 20, 30}));
}

TEST(Backprojection, WrongImageIsRejected) {
  const PinholeCamera camera{4, 2, 2.0, 2.0, 1.5, 0.5, {}};
  EXPECT_THROW((void)backproject(cv::Mat(3, 4, CV_32FC1), RayGrid(camera)), InputError);
  EXPECT_THROW((void)backproject(cv::Mat(2, 4, CV_16UC1), RayGrid(camera)), InputError);
}

}  // namespace
}  // namespace minemap::cloud
