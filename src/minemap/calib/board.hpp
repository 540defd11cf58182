#pragma once
// Calibration boards: a ChArUco board (chessboard with ArUco markers in its white squares,
// OpenCV 4.6 layout) or a plain chessboard, parsed from a compact spec and rendered for print.

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace minemap::calib {

enum class BoardKind { kCharuco, kChessboard };

// "charuco:5x7:0.04:0.02:DICT_6X6_250": squares x, squares y, square and marker side [m],
// dictionary. "chessboard:9x6:0.025": inner corners x, inner corners y, square side [m].
struct BoardSpec {
  BoardKind kind = BoardKind::kCharuco;
  int squares_x = 5;  // ChArUco: squares; chessboard: inner corners
  int squares_y = 7;  // odd by default: OpenCV >= 4.7 lays out even row counts differently
  double square_m = 0.04;
  double marker_m = 0.02;  // ChArUco only
  std::string dictionary = "DICT_6X6_250";

  [[nodiscard]] std::string to_string() const;
};

// Throws InputError naming the spec and the part at fault.
[[nodiscard]] BoardSpec parse_board_spec(const std::string& spec);

// The board with its corner ids and their coordinates in the board frame (metres, x right,
// y down from the board's top-left corner, z = 0).
class Board {
 public:
  explicit Board(BoardSpec spec);

  [[nodiscard]] const BoardSpec& spec() const { return spec_; }
  [[nodiscard]] int corner_count() const { return static_cast<int>(corners_board_.size()); }
  [[nodiscard]] const cv::Point3f& corner(int id) const {
    return corners_board_.at(static_cast<std::size_t>(id));
  }
  // Width and height of the printed pattern [m] (squares x/y times the square side).
  [[nodiscard]] cv::Size2d size_m() const;
  // ChArUco only (null for chessboards).
  [[nodiscard]] const cv::Ptr<cv::aruco::CharucoBoard>& charuco() const { return charuco_; }

 private:
  BoardSpec spec_;
  cv::Ptr<cv::aruco::CharucoBoard> charuco_;
  std::vector<cv::Point3f> corners_board_;
};

// The pattern rendered with an integer number of pixels per square chosen so that every
// marker bit covers whole pixels (exact layout), CV_8UC1, no margin.
struct BoardRaster {
  cv::Mat image;
  double metres_per_pixel = 0.0;
};
[[nodiscard]] BoardRaster render_board_exact(const Board& board);

// The pattern at the given print resolution with a white margin, CV_8UC1 (for PNG).
[[nodiscard]] cv::Mat render_board(const Board& board, double pixels_per_mm, double margin_mm);

// An SVG document whose width and height are in millimetres, so that it prints at scale.
[[nodiscard]] std::string board_svg(const Board& board, double margin_mm);

}  // namespace minemap::calib
