#pragma once
// Board corners in one image: ArUco markers, ChArUco corners interpolated from the markers
// found (so a partly occluded board still yields its visible corners), subpixel refinement;
// or a full chessboard.

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "minemap/calib/board.hpp"
#include "minemap/geometry/camera.hpp"

namespace minemap::calib {

struct DetectionConfig {
  int min_corners = 6;                  // fewer: the view is not used
  int chessboard_subpixel_window = 11;  // cornerSubPix half-window as OpenCV's stereo_calib sample
  // A second cornerSubPix pass with this half-window (0: OpenCV's pass only, the default,
  // which reproduces OpenCV's tutorial calibration). OpenCV's window can reach the marker
  // edges: on rendered boards it leaves corners up to ~0.8 px off, a 3 px window ~0.2 px.
  int charuco_subpixel_window = 0;
  bool refine_markers = false;  // recover missed markers from the layout (off, as OpenCV's sample)
};

// The corners one image shows: ids index Board::corner.
struct BoardView {
  std::string name;
  cv::Size image_size;
  std::vector<int> ids;
  std::vector<cv::Point2f> image_points;
  [[nodiscard]] std::vector<cv::Point3f> object_points(const Board& board) const;
};

// nullopt when fewer than min_corners corners are found (or, for a chessboard, the board is
// not complete). The image is CV_8UC1 or CV_8UC3.
// With a camera, ChArUco corners are interpolated from the board pose the markers give
// (OpenCV's calibration sample does this second pass) instead of per-marker homographies.
[[nodiscard]] std::optional<BoardView> detect_board(
    const cv::Mat& image, const Board& board, const DetectionConfig& config, std::string name = {},
    const std::optional<PinholeCamera>& camera = std::nullopt);

}  // namespace minemap::calib
