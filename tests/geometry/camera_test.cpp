#include "minemap/geometry/camera.hpp"

#include <gtest/gtest.h>

#include "minemap/core/error.hpp"

namespace minemap {
namespace {

PinholeCamera distorted_camera() {
  // TUM Freiburg-1 style distortion: strong radial terms.
  return {640, 480, 517.3, 516.5, 318.6, 255.3, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633}};
}

TEST(PinholeCamera, ProjectUnprojectRoundTripWithDistortion) {
  const PinholeCamera camera = distorted_camera();
  for (int v = 0; v < camera.height; v += 37) {
    for (int u = 0; u < camera.width; u += 41) {
      const Eigen::Vector2d pixel(u, v);
      const Eigen::Vector3d point = camera.unproject(pixel, 2.5);
      EXPECT_NEAR(point.z(), 2.5, 1e-12);
      const auto back = camera.project(point);
      ASSERT_TRUE(back.has_value());
      EXPECT_NEAR((*back - pixel).norm(), 0.0, 1e-8) << "pixel " << u << "," << v;
    }
  }
}

TEST(PinholeCamera, DistortionJacobianMatchesNumerical) {
  const PinholeCamera camera = distorted_camera();
  const double h = 1e-7;
  for (const Eigen::Vector2d& n :
       {Eigen::Vector2d(0.1, -0.2), Eigen::Vector2d(-0.5, 0.35), Eigen::Vector2d(0, 0)}) {
    const Eigen::Matrix2d analytic = camera.distortion_jacobian(n);
    Eigen::Matrix2d numeric;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d step = Eigen::Vector2d::Zero();
      step[k] = h;
      numeric.col(k) = (camera.distort(n + step) - camera.distort(n - step)) / (2 * h);
    }
    EXPECT_NEAR((analytic - numeric).norm(), 0.0, 1e-6);
  }
}

TEST(PinholeCamera, MatchesOpenCvModelOnAKnownPoint) {
  // x' = x(1 + k1 r^2) for k1 only: (0.2, 0.1), k1 = 0.1 -> r^2 = 0.05, factor 1.005.
  PinholeCamera camera{100, 100, 100, 100, 50, 50, {0.1, 0, 0, 0, 0}};
  const auto pixel = camera.project(Eigen::Vector3d(0.2, 0.1, 1.0));
  ASSERT_TRUE(pixel.has_value());
  EXPECT_NEAR(pixel->x(), 50 + 100 * 0.2 * 1.005, 1e-12);
  EXPECT_NEAR(pixel->y(), 50 + 100 * 0.1 * 1.005, 1e-12);
}

TEST(PinholeCamera, BehindCameraIsNotProjected) {
  EXPECT_FALSE(distorted_camera().project(Eigen::Vector3d(0, 0, -1)).has_value());
}

TEST(PinholeCamera, ValidateNamesTheBadValue) {
  PinholeCamera camera = distorted_camera();
  camera.fx = -1;
  try {
    camera.validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fx"), std::string::npos);
  }
}

}  // namespace
}  // namespace minemap
