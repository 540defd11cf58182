#include "minemap/calib/calibration.hpp"

#include <gtest/gtest.h>

#include <cstdio>

#include "board_renderer.hpp"
#include "minemap/calib/rectification.hpp"
#include "minemap/calib/report.hpp"
#include "minemap/core/error.hpp"

namespace minemap::calib {
namespace {

PinholeCamera left_camera() { return test::synthetic_camera(); }

PinholeCamera right_camera() {
  PinholeCamera c = left_camera();
  c.fx = 512.0;
  c.fy = 510.0;
  c.cx = 315.8;
  c.cy = 244.1;
  c.distortion = {-0.09, 0.03, -0.0004, 0.0006, 0.0};
  return c;
}

// Board poses in the left camera covering the image, tilted up to ~35 degrees.
std::vector<Rigid3d> board_poses(const Board& board) {
  std::vector<Rigid3d> poses;
  const double tilt = 0.55;
  const std::vector<std::array<double, 6>> views = {
      {0.03, 0.0, 0.50, 0.0, 0.0, 0.0},     {0.03, 0.0, 0.45, tilt, 0.0, 0.05},
      {0.03, 0.0, 0.45, -tilt, 0.0, -0.05}, {0.03, 0.0, 0.45, 0.0, tilt, 0.1},
      {0.03, 0.0, 0.45, 0.0, -tilt, -0.1},  {-0.08, -0.06, 0.55, 0.3, 0.3, 0.2},
      {0.14, -0.06, 0.55, 0.3, -0.3, -0.2}, {-0.08, 0.07, 0.55, -0.3, 0.3, 0.3},
      {0.14, 0.07, 0.55, -0.3, -0.3, -0.3}, {0.03, 0.0, 0.65, 0.2, -0.2, 1.57},
      {0.03, 0.0, 0.40, -0.25, 0.35, 0.0},  {0.05, 0.02, 0.42, 0.35, 0.25, -0.4}};
  for (const auto& v : views)
    poses.push_back(test::board_pose(board, {v[0], v[1], v[2]}, v[3], v[4], v[5]));
  return poses;
}

ViewList render_views(const Board& board, const PinholeCamera& camera,
                      const std::vector<Rigid3d>& camera_from_board, unsigned seed) {
  const test::BoardRenderer renderer(board, camera);
  DetectionConfig config;
  config.charuco_subpixel_window = 3;  // OpenCV's own window leaves ~1 px bias in cx here
  ViewList views;
  for (std::size_t i = 0; i < camera_from_board.size(); ++i) {
    views.push_back(
        detect_board(renderer.render(camera_from_board[i], 1.0, seed + static_cast<unsigned>(i)),
                     board, config, "view" + std::to_string(i)));
  }
  return views;
}

void expect_intrinsics(const PinholeCamera& estimate, const PinholeCamera& truth) {
  std::printf("fx %+.3f%%  fy %+.3f%%  cx %+.3f px  cy %+.3f px  k1 %+.4f\n",
              100.0 * (estimate.fx / truth.fx - 1.0), 100.0 * (estimate.fy / truth.fy - 1.0),
              estimate.cx - truth.cx, estimate.cy - truth.cy,
              estimate.distortion.k1 - truth.distortion.k1);
  EXPECT_NEAR(estimate.fx / truth.fx, 1.0, 0.002);
  EXPECT_NEAR(estimate.fy / truth.fy, 1.0, 0.002);
  EXPECT_NEAR(estimate.cx, truth.cx, 1.0);
  EXPECT_NEAR(estimate.cy, truth.cy, 1.0);
  EXPECT_NEAR(estimate.distortion.k1, truth.distortion.k1, 0.02);
}

TEST(Calibration, MonoRecoversKnownIntrinsicsFromRenderedCharucoViews) {
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  const ViewList views = render_views(board, left_camera(), board_poses(board), 1);
  const CalibrationResult result = calibrate_mono(board, views, {640, 480}, {});
  ASSERT_EQ(result.cameras.size(), 1u);
  const CameraCalibration& c = result.cameras[0];
  expect_intrinsics(c.camera, left_camera());
  EXPECT_LT(c.rms_px, 0.3);
  EXPECT_TRUE(result.passed());
  EXPECT_EQ(c.trial_rms_px.size(), 4u);
  EXPECT_EQ(c.rms_px, *std::min_element(c.trial_rms_px.begin(), c.trial_rms_px.end()));
  EXPECT_EQ(c.views.size(), 12u);
}

TEST(Calibration, StereoRecoversBaselineAndRectifies) {
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  const Rigid3d right_from_left(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY())),
      Eigen::Vector3d(-0.075, 0.001, 0.0));
  const std::vector<Rigid3d> left_poses = board_poses(board);
  std::vector<Rigid3d> right_poses;
  for (const Rigid3d& p : left_poses) right_poses.push_back(right_from_left * p);
  const ViewList left = render_views(board, left_camera(), left_poses, 100);
  const ViewList right = render_views(board, right_camera(), right_poses, 200);
  const CalibrationResult result = calibrate_stereo(board, left, right, {640, 480}, {640, 480}, {});
  ASSERT_TRUE(result.right_from_left.has_value());
  expect_intrinsics(result.cameras[0].camera, left_camera());
  expect_intrinsics(result.cameras[1].camera, right_camera());
  const Extrinsic& e = *result.right_from_left;
  std::printf("baseline %+.3f%%  rotation error %.5f rad  epipolar %.3f px\n",
              100.0 * (e.to_from_from.translation().norm() / 0.075 - 1.0),
              rotation_angle_rad(e.to_from_from.inverse() * right_from_left), e.epipolar_error_px);
  EXPECT_NEAR(e.to_from_from.translation().norm() / 0.075, 1.0, 0.005);
  EXPECT_LT(rotation_angle_rad(e.to_from_from.inverse() * right_from_left), 0.002);
  EXPECT_LT(e.epipolar_error_px, 0.2);
  EXPECT_TRUE(result.passed());

  const io::RigConfig rig = result.rig();
  ASSERT_TRUE(rig.stereo.has_value());
  const StereoRectification rectification = rectify_stereo(*rig.stereo);
  EXPECT_NEAR(rectification.baseline_m, 0.075, 0.075 * 0.005);
  EXPECT_EQ(result.cameras[0].views.size(), 12u);
  const std::string yaml = opencv_yaml(result);
  for (const char* key : {"M1", "D2", "R1", "P2", "Q"})
    EXPECT_NE(yaml.find(std::string(key) + ":"), std::string::npos);
  const nlohmann::json json = calibration_json(result);
  EXPECT_NEAR(json["right_from_left"]["baseline_m"].get<double>(), 0.075, 0.0004);
  EXPECT_EQ(json["cameras"][1]["label"], "right");
}

TEST(Calibration, RgbdRecoversTheRgbExtrinsic) {
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  PinholeCamera rgb;
  rgb.width = 800;
  rgb.height = 600;
  rgb.fx = rgb.fy = 610.0;
  rgb.cx = 401.5;
  rgb.cy = 297.0;
  rgb.distortion = {0.05, -0.02, 0.0, 0.0, 0.0};
  const Rigid3d right_from_left(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.075, 0.0, 0.0));
  const Rigid3d rgb_from_left(
      Eigen::Quaterniond(Eigen::AngleAxisd(-0.02, Eigen::Vector3d::UnitY())),
      Eigen::Vector3d(-0.0375, 0.002, 0.001));
  std::vector<Rigid3d> left_poses = board_poses(board), right_poses, rgb_poses;
  for (const Rigid3d& p : left_poses) {
    right_poses.push_back(right_from_left * p);
    rgb_poses.push_back(rgb_from_left * p);
  }
  const ViewList left = render_views(board, left_camera(), left_poses, 300);
  const ViewList right = render_views(board, left_camera(), right_poses, 400);
  const ViewList rgb_views = render_views(board, rgb, rgb_poses, 500);
  const CalibrationResult result =
      calibrate_rgbd(board, left, right, rgb_views, {640, 480}, {640, 480}, {800, 600}, {});
  ASSERT_EQ(result.cameras.size(), 3u);
  EXPECT_EQ(result.cameras[2].label, "rgb");
  EXPECT_DOUBLE_EQ(result.cameras[2].threshold_px, 3.0);
  // The poses were chosen for the left camera: the RGB camera sees the board off-centre and
  // its principal point is less constrained (1.3 px in cy), the focal lengths are not.
  const PinholeCamera& rgb_estimate = result.cameras[2].camera;
  EXPECT_NEAR(rgb_estimate.fx / rgb.fx, 1.0, 0.002);
  EXPECT_NEAR(rgb_estimate.fy / rgb.fy, 1.0, 0.002);
  EXPECT_NEAR(rgb_estimate.cx, rgb.cx, 2.0);
  EXPECT_NEAR(rgb_estimate.cy, rgb.cy, 2.0);
  ASSERT_TRUE(result.rgb_from_left.has_value());
  const Rigid3d& estimate = result.rgb_from_left->to_from_from;
  EXPECT_LT((estimate.translation() - rgb_from_left.translation()).norm(), 0.001);
  EXPECT_LT(rotation_angle_rad(estimate.inverse() * rgb_from_left), 0.005);
  std::printf(
      "rgb: fx %+.3f%% cy %+.2f px, rgb_from_left translation error %.2f mm, rotation %.4f rad\n",
      100.0 * (rgb_estimate.fx / rgb.fx - 1.0), rgb_estimate.cy - rgb.cy,
      1000.0 * (estimate.translation() - rgb_from_left.translation()).norm(),
      rotation_angle_rad(estimate.inverse() * rgb_from_left));
  const io::RigConfig rig = result.rig();
  ASSERT_TRUE(rig.rgb_camera.has_value());
  EXPECT_EQ(rig.rgb_camera->width, 800);
  EXPECT_LT((rig.rgb_from_depth.translation() - rgb_from_left.translation()).norm(), 0.001);
  EXPECT_NE(opencv_yaml(result).find("R_rgb"), std::string::npos);
}

TEST(Calibration, FailsItsThresholdWithAVerdict) {
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  const ViewList views = render_views(board, left_camera(), board_poses(board), 1);
  CalibrationConfig config;
  config.left_right_threshold_px = 0.001;
  const CalibrationResult result = calibrate_mono(board, views, {640, 480}, config);
  EXPECT_FALSE(result.passed());
  const cv::Mat picture = residual_picture(result.cameras[0]);
  EXPECT_EQ(picture.size(), cv::Size(640, 480));
}

TEST(Calibration, TooFewViewsIsAnInputError) {
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  ViewList views = render_views(board, left_camera(), board_poses(board), 1);
  views.resize(2);
  views.push_back(std::nullopt);
  try {
    (void)calibrate_mono(board, views, {640, 480}, {});
    ADD_FAILURE() << "two views were accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("found in 2 of 3 images, at least 3"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace minemap::calib
