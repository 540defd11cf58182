#include "minemap/calib/board.hpp"

#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "minemap/core/error.hpp"

namespace minemap::calib {

namespace {

const std::map<std::string, int>& dictionaries() {
  using namespace cv::aruco;
  static const std::map<std::string, int> names = {{"DICT_4X4_50", DICT_4X4_50},
                                                   {"DICT_4X4_100", DICT_4X4_100},
                                                   {"DICT_4X4_250", DICT_4X4_250},
                                                   {"DICT_4X4_1000", DICT_4X4_1000},
                                                   {"DICT_5X5_50", DICT_5X5_50},
                                                   {"DICT_5X5_100", DICT_5X5_100},
                                                   {"DICT_5X5_250", DICT_5X5_250},
                                                   {"DICT_5X5_1000", DICT_5X5_1000},
                                                   {"DICT_6X6_50", DICT_6X6_50},
                                                   {"DICT_6X6_100", DICT_6X6_100},
                                                   {"DICT_6X6_250", DICT_6X6_250},
                                                   {"DICT_6X6_1000", DICT_6X6_1000},
                                                   {"DICT_7X7_50", DICT_7X7_50},
                                                   {"DICT_7X7_100", DICT_7X7_100},
                                                   {"DICT_7X7_250", DICT_7X7_250},
                                                   {"DICT_7X7_1000", DICT_7X7_1000},
                                                   {"DICT_ARUCO_ORIGINAL", DICT_ARUCO_ORIGINAL}};
  return names;
}

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::stringstream stream(text);
  std::string part;
  while (std::getline(stream, part, separator)) parts.push_back(part);
  return parts;
}

[[noreturn]] void bad_spec(const std::string& spec, const std::string& what) {
  throw InputError("board spec '" + spec + "': " + what +
                   " (expected charuco:NXxNY:SQUARE_M:MARKER_M:DICT or chessboard:NXxNY:SQUARE_M)");
}

double parse_length(const std::string& spec, const std::string& text, const char* name) {
  std::size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    bad_spec(spec, std::string(name) + " '" + text + "' is not a number");
  }
  if (used != text.size() || !(value > 0.0) || !std::isfinite(value)) {
    bad_spec(spec, std::string(name) + " '" + text + "' must be a positive length in metres");
  }
  return value;
}

void parse_grid(const std::string& spec, const std::string& text, BoardSpec& board) {
  const std::vector<std::string> xy = split(text, 'x');
  try {
    std::size_t ux = 0, uy = 0;
    if (xy.size() != 2) throw std::invalid_argument("grid");
    board.squares_x = std::stoi(xy[0], &ux);
    board.squares_y = std::stoi(xy[1], &uy);
    if (ux != xy[0].size() || uy != xy[1].size()) throw std::invalid_argument("grid");
  } catch (const std::exception&) {
    bad_spec(spec, "grid '" + text + "' must look like 5x7");
  }
  if (board.squares_x < 2 || board.squares_y < 2 || board.squares_x > 100 ||
      board.squares_y > 100) {
    bad_spec(spec, "grid '" + text + "' must have 2 to 100 per side");
  }
}

}  // namespace

std::string BoardSpec::to_string() const {
  std::ostringstream out;
  if (kind == BoardKind::kCharuco) {
    out << "charuco:" << squares_x << 'x' << squares_y << ':' << square_m << ':' << marker_m << ':'
        << dictionary;
  } else {
    out << "chessboard:" << squares_x << 'x' << squares_y << ':' << square_m;
  }
  return out.str();
}

BoardSpec parse_board_spec(const std::string& spec) {
  const std::vector<std::string> parts = split(spec, ':');
  BoardSpec board;
  if (parts.empty()) bad_spec(spec, "empty");
  if (parts[0] == "charuco") {
    if (parts.size() != 5) bad_spec(spec, "a ChArUco spec has 5 fields");
    board.kind = BoardKind::kCharuco;
    parse_grid(spec, parts[1], board);
    board.square_m = parse_length(spec, parts[2], "square side");
    board.marker_m = parse_length(spec, parts[3], "marker side");
    if (board.marker_m >= board.square_m)
      bad_spec(spec, "the marker must be smaller than the square");
    if (!dictionaries().contains(parts[4])) bad_spec(spec, "unknown dictionary '" + parts[4] + "'");
    board.dictionary = parts[4];
    const int markers = board.squares_x * board.squares_y / 2;
    const cv::Ptr<cv::aruco::Dictionary> dict =
        cv::aruco::getPredefinedDictionary(dictionaries().at(board.dictionary));
    if (markers > dict->bytesList.rows) {
      bad_spec(spec, "the board needs " + std::to_string(markers) +
                         " markers, the dictionary has " + std::to_string(dict->bytesList.rows));
    }
  } else if (parts[0] == "chessboard") {
    if (parts.size() != 3) bad_spec(spec, "a chessboard spec has 3 fields");
    board.kind = BoardKind::kChessboard;
    parse_grid(spec, parts[1], board);
    board.square_m = parse_length(spec, parts[2], "square side");
    board.marker_m = 0.0;
    board.dictionary.clear();
  } else {
    bad_spec(spec, "unknown board type '" + parts[0] + "'");
  }
  return board;
}

Board::Board(BoardSpec spec) : spec_(std::move(spec)) {
  if (spec_.kind == BoardKind::kCharuco) {
    charuco_ = cv::aruco::CharucoBoard::create(
        spec_.squares_x, spec_.squares_y, static_cast<float>(spec_.square_m),
        static_cast<float>(spec_.marker_m),
        cv::aruco::getPredefinedDictionary(dictionaries().at(spec_.dictionary)));
    corners_board_ = charuco_->chessboardCorners;
    return;
  }
  for (int y = 0; y < spec_.squares_y; ++y) {
    for (int x = 0; x < spec_.squares_x; ++x) {
      // The first inner corner lies one square in from the pattern's top-left corner.
      corners_board_.emplace_back(static_cast<float>((x + 1) * spec_.square_m),
                                  static_cast<float>((y + 1) * spec_.square_m), 0.0f);
    }
  }
}

cv::Size2d Board::size_m() const {
  // A chessboard spec counts inner corners: the pattern has one square more per side.
  const int extra = spec_.kind == BoardKind::kChessboard ? 1 : 0;
  return {(spec_.squares_x + extra) * spec_.square_m, (spec_.squares_y + extra) * spec_.square_m};
}

BoardRaster render_board_exact(const Board& board) {
  const BoardSpec& s = board.spec();
  const cv::Size2d size = board.size_m();
  const int squares_x = static_cast<int>(std::lround(size.width / s.square_m));
  const int squares_y = static_cast<int>(std::lround(size.height / s.square_m));
  int pixels_per_square = 1;
  if (s.kind == BoardKind::kCharuco) {
    // Marker cells (bits plus a one-cell border) and the white gap must be whole pixels.
    const int cells = board.charuco()->dictionary->markerSize + 2;
    const double ratio = s.marker_m / s.square_m;
    pixels_per_square = 0;
    for (int p = cells; p <= 4000 && pixels_per_square == 0; ++p) {
      const double marker_px = p * ratio;
      const long rounded = std::lround(marker_px);
      if (std::abs(marker_px - static_cast<double>(rounded)) < 1e-6 && rounded % cells == 0 &&
          (p - rounded) % 2 == 0) {
        pixels_per_square = p;
      }
    }
    if (pixels_per_square == 0) pixels_per_square = 400;  // no exact grid: fine enough to print
  }
  BoardRaster raster;
  raster.metres_per_pixel = s.square_m / pixels_per_square;
  const cv::Size pixels(squares_x * pixels_per_square, squares_y * pixels_per_square);
  if (s.kind == BoardKind::kCharuco) {
    board.charuco()->draw(pixels, raster.image, 0, 1);
    return raster;
  }
  raster.image = cv::Mat(pixels, CV_8UC1, cv::Scalar(255));
  for (int y = 0; y < squares_y; ++y) {
    for (int x = 0; x < squares_x; ++x) {
      if ((x + y) % 2 == 0) {
        raster
            .image(cv::Rect(x * pixels_per_square, y * pixels_per_square, pixels_per_square,
                            pixels_per_square))
            .setTo(0);
      }
    }
  }
  return raster;
}

cv::Mat render_board(const Board& board, double pixels_per_mm, double margin_mm) {
  const BoardRaster exact = render_board_exact(board);
  const cv::Size2d size = board.size_m();
  const cv::Size pattern(static_cast<int>(std::lround(size.width * 1000.0 * pixels_per_mm)),
                         static_cast<int>(std::lround(size.height * 1000.0 * pixels_per_mm)));
  if (pattern.width < 8 || pattern.height < 8 || pattern.width > 20000 || pattern.height > 20000) {
    throw InputError("board image of " + std::to_string(pattern.width) + "x" +
                     std::to_string(pattern.height) +
                     " pixels: choose a resolution giving 8 to 20000 pixels per side");
  }
  const int margin = static_cast<int>(std::lround(margin_mm * pixels_per_mm));
  cv::Mat image(pattern.height + 2 * margin, pattern.width + 2 * margin, CV_8UC1, cv::Scalar(255));
  cv::Mat scaled;
  cv::resize(exact.image, scaled, pattern, 0, 0, cv::INTER_AREA);
  scaled.copyTo(image(cv::Rect(margin, margin, pattern.width, pattern.height)));
  return image;
}

std::string board_svg(const Board& board, double margin_mm) {
  const BoardRaster raster = render_board_exact(board);
  const double mm = raster.metres_per_pixel * 1000.0;
  const double width_mm = raster.image.cols * mm + 2 * margin_mm;
  const double height_mm = raster.image.rows * mm + 2 * margin_mm;
  std::ostringstream svg;
  svg.precision(10);
  svg << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width_mm << "mm\" height=\""
      << height_mm << "mm\" viewBox=\"0 0 " << width_mm << ' ' << height_mm << "\">\n"
      << "<title>" << board.spec().to_string() << "</title>\n"
      << "<rect width=\"" << width_mm << "\" height=\"" << height_mm
      << "\" fill=\"white\"/>\n<g fill=\"black\">\n";
  // Black runs of each pixel row, merged downwards while the run repeats exactly.
  const cv::Mat& image = raster.image;
  std::vector<uchar> covered(image.total(), 0);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols;) {
      if (image.at<uchar>(y, x) >= 128 || covered[static_cast<std::size_t>(y * image.cols + x)]) {
        ++x;
        continue;
      }
      int end = x;
      while (end < image.cols && image.at<uchar>(y, end) < 128) ++end;
      int rows = 1;
      auto same_run = [&](int yy) {
        for (int xx = x; xx < end; ++xx) {
          if (image.at<uchar>(yy, xx) >= 128) return false;
        }
        return (x == 0 || image.at<uchar>(yy, x - 1) >= 128) &&
               (end == image.cols || image.at<uchar>(yy, end) >= 128);
      };
      while (y + rows < image.rows && same_run(y + rows)) ++rows;
      for (int yy = y; yy < y + rows; ++yy) {
        std::fill_n(covered.begin() + yy * image.cols + x, end - x, uchar{1});
      }
      svg << "<rect x=\"" << margin_mm + x * mm << "\" y=\"" << margin_mm + y * mm << "\" width=\""
          << (end - x) * mm << "\" height=\"" << rows * mm << "\"/>\n";
      x = end;
    }
  }
  svg << "</g>\n</svg>\n";
  return svg.str();
}

}  // namespace minemap::calib
