#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgcodecs.hpp>

#include "minemap/calib/calibration.hpp"
#include "minemap/calib/rectification.hpp"
#include "minemap/io/image_io.hpp"
#include "support/test_data.hpp"

namespace minemap::calib {
namespace {

ViewList detect_all(const std::filesystem::path& folder, const std::vector<std::string>& names,
                    const Board& board, cv::Size& size) {
  ViewList views;
  for (const std::string& name : names) {
    const cv::Mat image = io::read_gray_image(folder / name);
    size = image.size();
    views.push_back(detect_board(image, board, {}, name));
  }
  return views;
}

const std::vector<std::string> kTutorialImages = {"img_00.jpg", "img_01.jpg", "img_02.jpg",
                                                  "img_03.jpg"};

// OpenCV's calibrate_camera_charuco sample, step by step, with the OpenCV installed here:
// markers, corners, a marker-based calibration, corners interpolated again from that camera,
// then calibrateCameraCharuco, whose RMS the sample writes as avg_reprojection_error.
double opencv_sample_rms(const std::filesystem::path& folder, const Board& board) {
  const cv::Ptr<cv::aruco::CharucoBoard>& charuco = board.charuco();
  const cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  std::vector<cv::Mat> images;
  std::vector<std::vector<std::vector<cv::Point2f>>> markers;
  std::vector<std::vector<int>> marker_ids;
  std::vector<std::vector<cv::Point2f>> all_markers;
  std::vector<int> all_ids, markers_per_view;
  for (const std::string& name : kTutorialImages) {
    images.push_back(cv::imread((folder / name).string(), cv::IMREAD_COLOR));
    std::vector<std::vector<cv::Point2f>> corners, rejected;
    std::vector<int> ids;
    cv::aruco::detectMarkers(images.back(), charuco->dictionary, corners, ids, parameters,
                             rejected);
    all_markers.insert(all_markers.end(), corners.begin(), corners.end());
    all_ids.insert(all_ids.end(), ids.begin(), ids.end());
    markers_per_view.push_back(static_cast<int>(ids.size()));
    markers.push_back(std::move(corners));
    marker_ids.push_back(std::move(ids));
  }
  const cv::Size size = images.front().size();
  cv::Mat k, d;
  cv::aruco::calibrateCameraAruco(all_markers, all_ids, markers_per_view, charuco, size, k, d);
  std::vector<cv::Mat> corners(images.size()), ids(images.size());
  for (std::size_t i = 0; i < images.size(); ++i) {
    cv::aruco::interpolateCornersCharuco(markers[i], marker_ids[i], images[i], charuco, corners[i],
                                         ids[i], k, d);
  }
  return cv::aruco::calibrateCameraCharuco(corners, ids, charuco, size, k, d);
}

TEST(RealPhotos, CharucoTutorialMatchesOpenCvsOwnCalibration) {
  MINEMAP_REQUIRE_DATA(data, "opencv_charuco_tutorial_photos");
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  cv::Size size;
  const ViewList views = detect_all(data / "images", kTutorialImages, board, size);
  for (const auto& v : views) ASSERT_TRUE(v.has_value());
  const CalibrationResult result = calibrate_mono(board, views, size, {});
  const CameraCalibration& c = result.cameras[0];
  const double opencv_rms = opencv_sample_rms(data / "images", board);
  std::cout << "charuco tutorial: fx " << c.camera.fx << " fy " << c.camera.fy << " cx "
            << c.camera.cx << " cy " << c.camera.cy << " rms " << c.rms_px
            << " px; OpenCV's sample with this OpenCV: rms " << opencv_rms << " px\n";
  // tutorial_camera_charuco.yml: fx 452.51, fy 456.77, avg_reprojection_error 0.1823 px.
  EXPECT_NEAR(c.camera.fx / 452.51, 1.0, 0.02);
  EXPECT_NEAR(c.camera.fy / 456.77, 1.0, 0.02);
  // The same error (RMS over all corners) as OpenCV's own sample on the same photos: no worse.
  EXPECT_LE(c.rms_px, opencv_rms);
  // The file's 0.1823 px came from an older OpenCV (December 2021), whose detection this one
  // does not reproduce (docs/calibration.md): within 3% of it.
  EXPECT_LE(c.rms_px, 0.1823 * 1.03);
  EXPECT_TRUE(result.passed());
}

TEST(RealPhotos, OccludedCharucoPhotoStillYieldsCorners) {
  MINEMAP_REQUIRE_DATA(data, "opencv_charuco_tutorial_photos");
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  const auto view =
      detect_board(io::read_gray_image(data / "images" / "chocclusion_original.jpg"), board, {});
  ASSERT_TRUE(view.has_value());
  EXPECT_GE(view->ids.size(), 10u);
  std::cout << "occluded photo: " << view->ids.size() << " of 24 corners\n";
}

void expect_stereo_calibrates(const std::filesystem::path& data,
                              const std::vector<std::string>& left_names,
                              const std::vector<std::string>& right_names,
                              const std::string& spec) {
  const Board board(parse_board_spec(spec));
  cv::Size left_size, right_size;
  const ViewList left = detect_all(data, left_names, board, left_size);
  const ViewList right = detect_all(data, right_names, board, right_size);
  CalibrationConfig config;
  config.fix_k3 = true;
  const CalibrationResult result =
      calibrate_stereo(board, left, right, left_size, right_size, config);
  const Extrinsic& e = *result.right_from_left;
  std::cout << data.filename() << ": left rms " << result.cameras[0].rms_px << " right rms "
            << result.cameras[1].rms_px << " stereo rms " << e.rms_px << " pairs " << e.pairs
            << " baseline " << e.to_from_from.translation().norm() << " epipolar "
            << e.epipolar_error_px << " px\n";
  EXPECT_TRUE(result.passed());
  EXPECT_LT(e.epipolar_error_px, 1.0);
  const StereoRectification r = rectify_stereo(*result.rig().stereo);
  EXPECT_GT(r.rectified.fx, 0.0);
  EXPECT_FALSE(r.rectify_left(io::read_gray_image(data / left_names[0])).empty());
}

TEST(RealPhotos, OpenCvStereoChessboardPairsCalibrateAndRectify) {
  MINEMAP_REQUIRE_DATA(data, "opencv_stereo_chessboard_pairs");
  std::vector<std::string> left, right;
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    left.push_back(cv::format("left%02d.jpg", i));
    right.push_back(cv::format("right%02d.jpg", i));
  }
  expect_stereo_calibrates(data, left, right, "chessboard:9x6:0.025");
}

TEST(RealPhotos, MrptStereoChessboardPairsCalibrateAndRectify) {
  MINEMAP_REQUIRE_DATA(data, "mrpt_stereo_calib_pairs");
  std::vector<std::string> left, right;
  for (int i = 0; i < 4; ++i) {
    left.push_back(std::to_string(i) + "_left.jpg");
    right.push_back(std::to_string(i) + "_right.jpg");
  }
  expect_stereo_calibrates(data, left, right, "chessboard:9x6:0.025");
}

}  // namespace
}  // namespace minemap::calib
