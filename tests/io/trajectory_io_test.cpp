#include "minemap/io/trajectory_io.hpp"

#include <gtest/gtest.h>

#include "minemap/core/error.hpp"
#include "support/test_data.hpp"
#include "test_files.hpp"

namespace minemap::io {
namespace {

using test::expect_input_error;
using test::write_file;

TEST(TumTrajectory, RoundTrip) {
  const auto dir = test::scratch_dir();
  Trajectory trajectory;
  for (int i = 0; i < 10; ++i) {
    trajectory.push_back(
        {1305031102.0 + 0.033 * i,
         Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitY())),
                 Eigen::Vector3d(0.1 * i, -0.2, 1.5 + i))});
  }
  write_tum_trajectory(dir / "t.txt", trajectory);
  const Trajectory back = read_tum_trajectory(dir / "t.txt");
  ASSERT_EQ(back.size(), trajectory.size());
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_NEAR(back[i].timestamp_s, trajectory[i].timestamp_s, 1e-6);
    EXPECT_TRUE(back[i].world_from_camera.matrix().isApprox(
        trajectory[i].world_from_camera.matrix(), 1e-8));
  }
}

TEST(TumTrajectory, MalformedInputNamesFileAndLine) {
  const auto dir = test::scratch_dir();
  write_file(dir / "fields.txt", "# c\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n");
  expect_input_error([&] { (void)read_tum_trajectory(dir / "fields.txt"); },
                     {"fields.txt:3", "expected 8 fields"});
  write_file(dir / "nan.txt", "1 0 0 nan 0 0 0 1\n");
  expect_input_error([&] { (void)read_tum_trajectory(dir / "nan.txt"); }, {"nan.txt:1", "tz"});
  write_file(dir / "text.txt", "1 0 0 x 0 0 0 1\n");
  expect_input_error([&] { (void)read_tum_trajectory(dir / "text.txt"); },
                     {"text.txt:1", "'x' is not a number"});
  write_file(dir / "quat.txt", "1 0 0 0 0 0 0 2\n");
  expect_input_error([&] { (void)read_tum_trajectory(dir / "quat.txt"); },
                     {"quat.txt:1", "quaternion norm"});
  write_file(dir / "order.txt", "2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
  expect_input_error([&] { (void)read_tum_trajectory(dir / "order.txt"); },
                     {"order.txt:2", "not after"});
  expect_input_error([&] { (void)read_tum_trajectory(dir / "absent.txt"); },
                     {"absent.txt", "not found"});
}

TEST(TumTrajectory, ReadsRealGroundTruthAndEstimates) {
  MINEMAP_REQUIRE_DATA(folder, "tum_rgbd_freiburg1_xyz");
  EXPECT_EQ(read_tum_trajectory(folder / "groundtruth.txt").size(), 3000u);
  EXPECT_EQ(read_tum_trajectory(folder / "estimates/orb_slam2_rgbd/CameraTrajectory.txt").size(),
            792u);
}

}  // namespace
}  // namespace minemap::io
