// `minemap calib board|mono|stereo|rgbd`: printable boards and camera/rig calibration.

#include <spdlog/spdlog.h>

#include <algorithm>
#include <map>
#include <memory>

#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/calib/calibration.hpp"
#include "minemap/calib/report.hpp"
#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/image_io.hpp"

namespace minemap::app {

namespace fs = std::filesystem;

namespace {

struct BoardOptions {
  std::string board = "charuco:5x7:0.04:0.02:DICT_6X6_250";
  std::string out;
  double pixels_per_mm = 10.0;
  double margin_mm = 10.0;
};

void run_board(const BoardOptions& o) {
  const calib::Board board(calib::parse_board_spec(o.board));
  const fs::path png = o.out, svg = fs::path(o.out).replace_extension(".svg");
  if (png.extension() != ".png") throw InputError(at_file(png, "the board image must end in .png"));
  io::write_image(png, calib::render_board(board, o.pixels_per_mm, o.margin_mm));
  io::write_text_atomically(svg, calib::board_svg(board, o.margin_mm));
  const cv::Size2d size = board.size_m();
  spdlog::info(
      "{}: {:.0f} x {:.0f} mm pattern, {:.0f} mm margin -> {} ({} px/mm), {} (print at 100%)",
      o.board, size.width * 1000, size.height * 1000, o.margin_mm, png.string(), o.pixels_per_mm,
      svg.string());
}

struct CalibOptions {
  std::string images, board = "charuco:5x7:0.04:0.02:DICT_6X6_250", out;
  bool json = false;
  calib::CalibrationConfig config;
  calib::DetectionConfig detection;
};

bool is_image(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e == ".png" || e == ".jpg" || e == ".jpeg" || e == ".bmp" || e == ".tif" || e == ".tiff";
}

// The images of a folder grouped by name: each role's token ("left", "right", "rgb") is cut
// out of the file name, and files whose remaining names agree form one view.
std::vector<std::vector<fs::path>> group_images(const fs::path& folder,
                                                const std::vector<std::string>& roles) {
  if (!fs::is_directory(folder)) throw InputError(at_file(folder, "image folder not found"));
  std::map<std::string, std::vector<fs::path>> groups;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
    if (!entry.is_regular_file() || !is_image(entry.path())) continue;
    std::string name = entry.path().filename().string();
    std::size_t role = roles.size();
    for (std::size_t r = 0; r < roles.size(); ++r) {
      const std::size_t at = roles[r].empty() ? std::string::npos : name.find(roles[r]);
      if (roles[r].empty() || at != std::string::npos) {
        if (at != std::string::npos) name.erase(at, roles[r].size());
        role = r;
        break;
      }
    }
    if (role == roles.size()) continue;
    auto& group = groups[name];
    group.resize(roles.size());
    group[role] = entry.path();
  }
  std::vector<std::vector<fs::path>> views;
  for (auto& [key, group] : groups) {
    if (std::all_of(group.begin(), group.end(), [](const fs::path& p) { return !p.empty(); })) {
      views.push_back(group);
    } else {
      spdlog::warn("{}: {} has no partner for every camera, skipped", folder.string(), key);
    }
  }
  if (views.empty()) {
    std::string wanted = roles.size() == 1 ? "images" : "image sets named with";
    for (const std::string& r : roles) wanted += r.empty() ? "" : " '" + r + "'";
    throw InputError(at_file(folder, "no " + wanted + " found"));
  }
  return views;
}

struct Detected {
  calib::ViewList views;
  cv::Size size;
};

// Images of another size than most of this camera's are skipped (a board render, a photo
// from another camera), each with a warning.
Detected detect(const std::vector<std::vector<fs::path>>& sets, std::size_t role,
                const calib::Board& board, const calib::DetectionConfig& detection) {
  std::vector<cv::Mat> images;
  std::map<std::pair<int, int>, int> sizes;
  for (const auto& set : sets) {
    images.push_back(io::read_gray_image(set[role]));
    ++sizes[{images.back().cols, images.back().rows}];
  }
  const auto most = std::max_element(
      sizes.begin(), sizes.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  Detected d;
  d.size = cv::Size(most->first.first, most->first.second);
  for (std::size_t i = 0; i < sets.size(); ++i) {
    const fs::path& file = sets[i][role];
    if (images[i].size() != d.size) {
      spdlog::warn("{}: {}x{}, not the {}x{} of the other images, skipped", file.string(),
                   images[i].cols, images[i].rows, d.size.width, d.size.height);
      d.views.emplace_back(std::nullopt);
      continue;
    }
    d.views.push_back(calib::detect_board(images[i], board, detection, file.filename().string()));
    if (!d.views.back()) spdlog::warn("{}: no board found", file.string());
  }
  return d;
}

void write_outputs(const CalibOptions& o, const calib::CalibrationResult& result) {
  const fs::path out = o.out;
  const std::string e = out.extension().string();
  if (e != ".yaml" && e != ".yml" && e != ".json") {
    throw InputError(at_file(out, "the rig configuration must end in .yaml, .yml or .json"));
  }
  const fs::path stem = fs::path(out).replace_extension();
  const nlohmann::json report = calib::calibration_json(result);
  io::write_text_atomically(stem.string() + ".report.json", report.dump(2) + "\n");
  for (const calib::CameraCalibration& c : result.cameras) {
    io::write_image(stem.string() + "." + c.label + ".residuals.png", calib::residual_picture(c));
    spdlog::info(
        "{}: fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f}, RMS {:.3f} px over {} views (threshold "
        "{:.3f}): {}",
        c.label, c.camera.fx, c.camera.fy, c.camera.cx, c.camera.cy, c.rms_px, c.views.size(),
        c.threshold_px, c.passed() ? "pass" : "FAIL");
  }
  for (const auto* e2 : {&result.right_from_left, &result.rgb_from_left}) {
    if (*e2) {
      spdlog::info(
          "{}_from_{}: {:.4f} m over {} pairs, stereo RMS {:.3f} px, epipolar error {:.3f} px",
          (*e2)->to, (*e2)->from, (*e2)->to_from_from.translation().norm(), (*e2)->pairs,
          (*e2)->rms_px, (*e2)->epipolar_error_px);
    }
  }
  if (o.json) print_json(report);
  if (!result.passed()) {
    for (const calib::CameraCalibration& c : result.cameras) {
      if (!c.passed()) {
        throw InputError("calibration rejected: " + c.label + " camera RMS " +
                         cv::format("%.3f", c.rms_px) + " px exceeds its threshold " +
                         cv::format("%.3f", c.threshold_px) + " px (report: " + stem.string() +
                         ".report.json)");
      }
    }
  }
  io::write_rig_config(out, result.rig());
  io::write_text_atomically(stem.string() + ".opencv.yml", calib::opencv_yaml(result));
  spdlog::info("calibration accepted -> {}, {}.opencv.yml", out.string(), stem.string());
}

void run_calibration(const CalibOptions& o, const std::string& mode) {
  const calib::Board board(calib::parse_board_spec(o.board));
  const std::vector<std::string> roles = mode == "mono" ? std::vector<std::string>{""}
                                         : mode == "stereo"
                                             ? std::vector<std::string>{"left", "right"}
                                             : std::vector<std::string>{"left", "right", "rgb"};
  const auto sets = group_images(o.images, roles);
  spdlog::info("{}: {} image sets, board {}", o.images, sets.size(), board.spec().to_string());
  std::vector<Detected> cameras;
  for (std::size_t r = 0; r < roles.size(); ++r)
    cameras.push_back(detect(sets, r, board, o.detection));
  calib::CalibrationResult result;
  if (mode == "mono") {
    result = calib::calibrate_mono(board, cameras[0].views, cameras[0].size, o.config);
  } else if (mode == "stereo") {
    result = calib::calibrate_stereo(board, cameras[0].views, cameras[1].views, cameras[0].size,
                                     cameras[1].size, o.config);
  } else {
    result = calib::calibrate_rgbd(board, cameras[0].views, cameras[1].views, cameras[2].views,
                                   cameras[0].size, cameras[1].size, cameras[2].size, o.config);
  }
  write_outputs(o, result);
}

void add_calibration_subcommand(CLI::App& calib, Action& action, const std::string& mode,
                                const std::string& help) {
  auto o = std::make_shared<CalibOptions>();
  CLI::App* c = calib.add_subcommand(mode, help);
  c->add_option("--images", o->images,
                mode == "mono" ? "Folder of board images"
                               : "Folder of image sets, names containing left/right" +
                                     std::string(mode == "rgbd" ? "/rgb" : "") +
                                     " (e.g. 0_left.png, 0_right.png)")
      ->required();
  c->add_option("--board", o->board,
                "charuco:NXxNY:SQUARE_M:MARKER_M:DICT (squares) or chessboard:NXxNY:SQUARE_M "
                "(inner corners)")
      ->capture_default_str();
  c->add_option(
       "--out", o->out,
       "Rig configuration to write (.yaml/.json); report, OpenCV YAML, residuals beside it")
      ->required();
  c->add_flag("--json", o->json, "Print the report as JSON on stdout");
  c->add_option("--trials", o->config.trials,
                "Calibrations on resampled view subsets; the lowest error is kept")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--subset", o->config.subset_fraction, "Fraction of views per resampled trial")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 1.0));
  c->add_option("--min-views", o->config.min_views, "Fewest usable views (pairs) accepted")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--threshold", o->config.left_right_threshold_px,
                "Largest accepted RMS of the left/right/mono camera [px]")
      ->capture_default_str();
  if (mode == "rgbd") {
    c->add_option("--rgb-threshold", o->config.rgb_threshold_px,
                  "Largest accepted RMS of the RGB camera [px]")
        ->capture_default_str();
  }
  c->add_flag("--fix-k3", o->config.fix_k3, "Do not estimate k3 (few or frontal views)");
  c->add_option("--subpixel-window", o->detection.charuco_subpixel_window,
                "Extra ChArUco cornerSubPix pass with this half-window (0: OpenCV's only)")
      ->capture_default_str();
  c->add_flag("--refine-markers", o->detection.refine_markers,
              "Recover missed ArUco markers from the board layout");
  c->callback([o, mode, &action] { action = [o, mode] { run_calibration(*o, mode); }; });
}

}  // namespace

void add_calib_command(CLI::App& root, Action& action) {
  CLI::App* calib = root.add_subcommand(
      "calib", "Calibration boards and camera/rig calibration (ChArUco, chessboard)");
  calib->require_subcommand(1);

  auto board = std::make_shared<BoardOptions>();
  CLI::App* b = calib->add_subcommand(
      "board", "Write a printable board: PNG and SVG (exact millimetre scale)");
  b->add_option("--board", board->board, "Board spec")->capture_default_str();
  b->add_option("--out", board->out, "PNG to write; the SVG goes beside it")->required();
  b->add_option("--px-per-mm", board->pixels_per_mm, "PNG resolution [px/mm]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  b->add_option("--margin-mm", board->margin_mm, "White margin [mm]")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  b->callback([board, &action] { action = [board] { run_board(*board); }; });

  add_calibration_subcommand(*calib, action, "mono", "Calibrate one camera");
  add_calibration_subcommand(*calib, action, "stereo",
                             "Calibrate a stereo pair (left, right and their extrinsic)");
  add_calibration_subcommand(
      *calib, action, "rgbd",
      "Calibrate a stereo depth camera with its RGB camera (left, right, rgb)");
}

}  // namespace minemap::app
