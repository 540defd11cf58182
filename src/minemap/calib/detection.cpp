#include "minemap/calib/detection.hpp"

#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "minemap/calib/rectification.hpp"

namespace minemap::calib {

std::vector<cv::Point3f> BoardView::object_points(const Board& board) const {
  std::vector<cv::Point3f> points;
  points.reserve(ids.size());
  for (int id : ids) points.push_back(board.corner(id));
  return points;
}

namespace {

cv::Mat to_gray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

std::optional<BoardView> detect_charuco(const cv::Mat& gray, const Board& board,
                                        const DetectionConfig& config, BoardView view,
                                        const std::optional<PinholeCamera>& camera) {
  const cv::Ptr<cv::aruco::CharucoBoard>& charuco = board.charuco();
  const cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  std::vector<std::vector<cv::Point2f>> markers, rejected;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(gray, charuco->dictionary, markers, marker_ids, parameters, rejected);
  if (config.refine_markers && !marker_ids.empty()) {
    cv::aruco::refineDetectedMarkers(gray, charuco, markers, marker_ids, rejected);
  }
  if (marker_ids.empty()) return std::nullopt;
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  if (camera) {
    cv::aruco::interpolateCornersCharuco(markers, marker_ids, gray, charuco, corners, ids,
                                         camera_matrix(*camera), distortion_vector(*camera));
  } else {
    cv::aruco::interpolateCornersCharuco(markers, marker_ids, gray, charuco, corners, ids);
  }
  if (static_cast<int>(ids.size()) < config.min_corners) return std::nullopt;
  if (config.charuco_subpixel_window > 0) {
    // A window that stays inside the white gap around the corner: OpenCV's own window can
    // reach the marker edges and pull the corner towards them.
    const int w = config.charuco_subpixel_window;
    cv::cornerSubPix(gray, corners, cv::Size(w, w), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 0.001));
  }
  // Corners on one line say nothing about a homography: such a view cannot be used.
  if (cv::aruco::testCharucoCornersCollinear(charuco, ids)) return std::nullopt;
  view.ids = std::move(ids);
  view.image_points = std::move(corners);
  return view;
}

std::optional<BoardView> detect_chessboard(const cv::Mat& gray, const Board& board,
                                           const DetectionConfig& config, BoardView view) {
  const cv::Size pattern(board.spec().squares_x, board.spec().squares_y);
  std::vector<cv::Point2f> corners;
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE;
  if (!cv::findChessboardCorners(gray, pattern, corners, flags)) return std::nullopt;
  const int w = config.chessboard_subpixel_window;
  cv::cornerSubPix(gray, corners, cv::Size(w, w), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
  if (static_cast<int>(corners.size()) < config.min_corners) return std::nullopt;
  view.ids.resize(corners.size());
  for (std::size_t i = 0; i < corners.size(); ++i) view.ids[i] = static_cast<int>(i);
  view.image_points = std::move(corners);
  return view;
}

}  // namespace

std::optional<BoardView> detect_board(const cv::Mat& image, const Board& board,
                                      const DetectionConfig& config, std::string name,
                                      const std::optional<PinholeCamera>& camera) {
  const cv::Mat gray = to_gray(image);
  BoardView view;
  view.name = std::move(name);
  view.image_size = gray.size();
  if (board.spec().kind == BoardKind::kCharuco)
    return detect_charuco(gray, board, config, std::move(view), camera);
  return detect_chessboard(gray, board, config, std::move(view));
}

}  // namespace minemap::calib
