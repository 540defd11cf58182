#include "minemap/calib/board.hpp"

#include <gtest/gtest.h>

#include <regex>

#include "board_renderer.hpp"
#include "minemap/calib/detection.hpp"
#include "minemap/core/error.hpp"

namespace minemap::calib {
namespace {

// Largest distance in pixels between a detected corner and its true projection.
template <class View>
double worst_corner_error(const Board& board, const PinholeCamera& camera,
                          const Rigid3d& camera_from_board, const View& view) {
  double worst = 0.0;
  for (std::size_t i = 0; i < view.ids.size(); ++i) {
    const cv::Point3f c = board.corner(view.ids[i]);
    const Eigen::Vector2d truth =
        *camera.project(camera_from_board * Eigen::Vector3d(c.x, c.y, c.z));
    worst = std::max(
        worst, std::hypot(truth.x() - view.image_points[i].x, truth.y() - view.image_points[i].y));
  }
  return worst;
}

TEST(BoardSpec, ParsesCharucoAndChessboard) {
  const BoardSpec charuco = parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250");
  EXPECT_EQ(charuco.kind, BoardKind::kCharuco);
  EXPECT_EQ(charuco.squares_x, 5);
  EXPECT_EQ(charuco.squares_y, 7);
  EXPECT_DOUBLE_EQ(charuco.square_m, 0.04);
  EXPECT_DOUBLE_EQ(charuco.marker_m, 0.02);
  EXPECT_EQ(charuco.dictionary, "DICT_6X6_250");
  EXPECT_EQ(parse_board_spec(charuco.to_string()).to_string(), charuco.to_string());
  const BoardSpec chess = parse_board_spec("chessboard:9x6:0.025");
  EXPECT_EQ(chess.kind, BoardKind::kChessboard);
  EXPECT_EQ(chess.squares_x, 9);
  EXPECT_EQ(chess.squares_y, 6);
  EXPECT_EQ(Board(chess).corner_count(), 54);
  EXPECT_EQ(Board(charuco).corner_count(), 24);
}

TEST(BoardSpec, RejectsBadSpecsNamingThePart) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"charuco:5x7:0.04:0.02", "5 fields"},
      {"charuco:5y7:0.04:0.02:DICT_6X6_250", "grid '5y7'"},
      {"charuco:5x7:abc:0.02:DICT_6X6_250", "'abc' is not a number"},
      {"charuco:5x7:0.04:-0.02:DICT_6X6_250", "'-0.02' must be a positive"},
      {"charuco:5x7:0.02:0.04:DICT_6X6_250", "marker must be smaller"},
      {"charuco:5x7:0.04:0.02:DICT_9X9", "unknown dictionary 'DICT_9X9'"},
      {"charuco:20x20:0.04:0.02:DICT_4X4_50", "needs 200 markers"},
      {"chessboard:9x6", "3 fields"},
      {"chessboard:1x6:0.02", "2 to 100"},
      {"circles:4x11:0.02", "unknown board type 'circles'"}};
  for (const auto& [spec, message] : cases) {
    try {
      (void)parse_board_spec(spec);
      ADD_FAILURE() << spec << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(spec), std::string::npos) << e.what();
    }
  }
}

TEST(BoardRender, PngAndSvgHaveExactMillimetreScale) {
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  const cv::Mat png = render_board(board, 10.0, 10.0);  // 10 px/mm, 10 mm margin
  EXPECT_EQ(png.cols, 2000 + 200);
  EXPECT_EQ(png.rows, 2800 + 200);
  const std::string svg = board_svg(board, 10.0);
  EXPECT_NE(svg.find("width=\"220mm\" height=\"300mm\""), std::string::npos);
  // Top-left square of the OpenCV 4.6 layout is black: a 40 mm rect at the margin.
  EXPECT_NE(svg.find("<rect x=\"10\" y=\"10\" width=\"40\""), std::string::npos);
  // Exact raster: each 6x6 marker bit (2.5 mm) is a whole number of pixels.
  const BoardRaster raster = render_board_exact(board);
  EXPECT_NEAR(std::fmod(0.0025 / raster.metres_per_pixel, 1.0), 0.0, 1e-9);
}

TEST(Detection, FindsEveryCharucoCornerAtItsProjection) {
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  const PinholeCamera camera = test::synthetic_camera();
  const test::BoardRenderer renderer(board, camera);
  const Rigid3d camera_from_board = test::board_pose(board, {0.0, 0.0, 0.45}, 0.3, -0.2, 0.1);
  DetectionConfig config;
  config.charuco_subpixel_window = 3;
  const auto view = detect_board(renderer.render(camera_from_board), board, config);
  ASSERT_TRUE(view.has_value());
  EXPECT_EQ(view->ids.size(), 24u);
  EXPECT_LT(worst_corner_error(board, camera, camera_from_board, *view), 0.25);
}

TEST(Detection, PartlyOccludedCharucoBoardStillYieldsCorners) {
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  const PinholeCamera camera = test::synthetic_camera();
  const test::BoardRenderer renderer(board, camera);
  cv::Mat image = renderer.render(test::board_pose(board, {0.0, 0.0, 0.45}, 0.1, 0.1, 0.0));
  // A dark object over the board's left third: its corners are lost, the rest are found.
  cv::rectangle(image, cv::Rect(0, 0, 260, 480), cv::Scalar(60), cv::FILLED);
  const auto view = detect_board(image, board, {});
  ASSERT_TRUE(view.has_value());
  EXPECT_GE(view->ids.size(), 8u);
  EXPECT_LT(view->ids.size(), 24u);
}

TEST(Detection, ChessboardCornersInRowOrder) {
  const Board board(parse_board_spec("chessboard:9x6:0.025"));
  const PinholeCamera camera = test::synthetic_camera();
  const test::BoardRenderer renderer(board, camera);
  const Rigid3d camera_from_board = test::board_pose(board, {0.0, 0.0, 0.5}, 0.2, 0.2, 0.05);
  const auto view = detect_board(renderer.render(camera_from_board), board, {});
  ASSERT_TRUE(view.has_value());
  ASSERT_EQ(view->ids.size(), 54u);
  EXPECT_LT(worst_corner_error(board, camera, camera_from_board, *view), 0.25);
}

TEST(Detection, NoBoardGivesNothing) {
  const Board board(parse_board_spec("charuco:5x7:0.04:0.02:DICT_6X6_250"));
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  EXPECT_FALSE(detect_board(blank, board, {}).has_value());
  EXPECT_FALSE(
      detect_board(blank, Board(parse_board_spec("chessboard:9x6:0.025")), {}).has_value());
}

}  // namespace
}  // namespace minemap::calib
