#include "minemap/calib/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <random>

#include "minemap/calib/rectification.hpp"
#include "minemap/core/error.hpp"

namespace minemap::calib {

namespace {

const cv::TermCriteria kCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12);

struct Intrinsics {
  cv::Mat k, d;
};

std::vector<const BoardView*> usable(const ViewList& views) {
  std::vector<const BoardView*> out;
  for (const auto& v : views) {
    if (v) out.push_back(&*v);
  }
  return out;
}

Intrinsics fit_intrinsics(const Board& board, const std::vector<const BoardView*>& views,
                          cv::Size size, int flags) {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  for (const BoardView* v : views) {
    object.push_back(v->object_points(board));
    image.push_back(v->image_points);
  }
  Intrinsics intrinsics;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::calibrateCamera(object, image, size, intrinsics.k, intrinsics.d, rvecs, tvecs, flags,
                      kCriteria);
  return intrinsics;
}

// Every usable view's residuals with the board pose solved for these intrinsics.
std::vector<ViewResidual> residuals(const Board& board, const std::vector<const BoardView*>& views,
                                    const Intrinsics& intrinsics, double& rms_px) {
  std::vector<ViewResidual> out;
  double sum = 0.0;
  std::size_t count = 0;
  for (const BoardView* v : views) {
    const std::vector<cv::Point3f> object = v->object_points(board);
    cv::Mat rvec, tvec;
    cv::solvePnP(object, v->image_points, intrinsics.k, intrinsics.d, rvec, tvec);
    cv::solvePnPRefineLM(object, v->image_points, intrinsics.k, intrinsics.d, rvec, tvec,
                         kCriteria);
    ViewResidual r;
    r.name = v->name;
    r.corners = static_cast<int>(object.size());
    r.detected = v->image_points;
    cv::projectPoints(object, rvec, tvec, intrinsics.k, intrinsics.d, r.reprojected);
    double view_sum = 0.0;
    for (std::size_t i = 0; i < object.size(); ++i) {
      const cv::Point2f e = r.detected[i] - r.reprojected[i];
      view_sum += e.dot(e);
    }
    r.rms_px = std::sqrt(view_sum / static_cast<double>(object.size()));
    sum += view_sum;
    count += object.size();
    out.push_back(std::move(r));
  }
  rms_px = count ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
  return out;
}

CameraCalibration calibrate_camera(const Board& board, const ViewList& views, cv::Size size,
                                   const CalibrationConfig& config, const std::string& label,
                                   double threshold_px) {
  const std::vector<const BoardView*> all = usable(views);
  if (static_cast<int>(all.size()) < std::max(config.min_views, 1)) {
    throw InputError(label + " camera: the board was found in " + std::to_string(all.size()) +
                     " of " + std::to_string(views.size()) + " images, at least " +
                     std::to_string(config.min_views) + " are needed");
  }
  const int flags = config.fix_k3 ? cv::CALIB_FIX_K3 : 0;
  const int subset =
      std::max(config.min_views, static_cast<int>(std::ceil(config.subset_fraction * all.size())));
  const bool resample = subset < static_cast<int>(all.size());
  std::mt19937 random(config.seed);
  CameraCalibration best;
  best.rms_px = std::numeric_limits<double>::infinity();
  const int trials = resample ? std::max(config.trials, 1) : 1;
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<const BoardView*> chosen = all;
    if (trial > 0) {
      std::shuffle(chosen.begin(), chosen.end(), random);
      chosen.resize(static_cast<std::size_t>(subset));
    }
    const Intrinsics intrinsics = fit_intrinsics(board, chosen, size, flags);
    double rms = 0.0;
    std::vector<ViewResidual> view_residuals = residuals(board, all, intrinsics, rms);
    best.trial_rms_px.push_back(rms);
    if (rms < best.rms_px) {
      best.rms_px = rms;
      best.kept_trial = trial;
      best.camera = camera_from_opencv(intrinsics.k, intrinsics.d, size);
      best.views = std::move(view_residuals);
    }
  }
  best.label = label;
  best.threshold_px = threshold_px;
  return best;
}

Extrinsic calibrate_extrinsic(const Board& board, const ViewList& a_views, const ViewList& b_views,
                              const CameraCalibration& a, const CameraCalibration& b,
                              const CalibrationConfig& config) {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> a_points, b_points;
  std::vector<cv::Point2f> a_all, b_all;
  const std::size_t n = std::min(a_views.size(), b_views.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!a_views[i] || !b_views[i]) continue;
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> pa, pb;
    const BoardView& va = *a_views[i];
    const BoardView& vb = *b_views[i];
    for (std::size_t j = 0; j < va.ids.size(); ++j) {
      const auto it = std::find(vb.ids.begin(), vb.ids.end(), va.ids[j]);
      if (it == vb.ids.end()) continue;
      o.push_back(board.corner(va.ids[j]));
      pa.push_back(va.image_points[j]);
      pb.push_back(vb.image_points[static_cast<std::size_t>(it - vb.ids.begin())]);
    }
    if (o.size() < 6) continue;
    a_all.insert(a_all.end(), pa.begin(), pa.end());
    b_all.insert(b_all.end(), pb.begin(), pb.end());
    object.push_back(std::move(o));
    a_points.push_back(std::move(pa));
    b_points.push_back(std::move(pb));
  }
  if (static_cast<int>(object.size()) < std::max(config.min_views, 1)) {
    throw InputError(a.label + "/" + b.label + ": the board was seen by both cameras in " +
                     std::to_string(object.size()) + " image pairs, at least " +
                     std::to_string(config.min_views) + " are needed");
  }
  cv::Mat ka = camera_matrix(a.camera), da = distortion_vector(a.camera);
  cv::Mat kb = camera_matrix(b.camera), db = distortion_vector(b.camera);
  cv::Mat rotation, translation, essential, fundamental;
  Extrinsic e;
  e.from = a.label;
  e.to = b.label;
  e.rms_px = cv::stereoCalibrate(object, a_points, b_points, ka, da, kb, db,
                                 cv::Size(a.camera.width, a.camera.height), rotation, translation,
                                 essential, fundamental, cv::CALIB_FIX_INTRINSIC, kCriteria);
  e.to_from_from = rigid_from_opencv(rotation, translation);
  e.pairs = static_cast<int>(object.size());
  if (a.camera.width == b.camera.width && a.camera.height == b.camera.height) {
    const io::StereoPair pair{a.camera, b.camera, e.to_from_from};
    e.epipolar_error_px = epipolar_error_px(pair, rectify_stereo(pair), a_all, b_all);
  }
  return e;
}

}  // namespace

bool CalibrationResult::passed() const {
  return std::all_of(cameras.begin(), cameras.end(),
                     [](const CameraCalibration& c) { return c.passed(); });
}

io::RigConfig CalibrationResult::rig() const {
  io::RigConfig rig;
  rig.depth_camera = cameras.at(0).camera;
  if (right_from_left)
    rig.stereo =
        io::StereoPair{cameras.at(0).camera, cameras.at(1).camera, right_from_left->to_from_from};
  if (rgb_from_left) {
    rig.rgb_camera = cameras.at(2).camera;
    rig.rgb_from_depth = rgb_from_left->to_from_from;
  }
  return rig;
}

CalibrationResult calibrate_mono(const Board& board, const ViewList& views, cv::Size image_size,
                                 const CalibrationConfig& config) {
  CalibrationResult result;
  result.cameras.push_back(
      calibrate_camera(board, views, image_size, config, "camera", config.left_right_threshold_px));
  return result;
}

CalibrationResult calibrate_stereo(const Board& board, const ViewList& left, const ViewList& right,
                                   cv::Size left_size, cv::Size right_size,
                                   const CalibrationConfig& config) {
  CalibrationResult result;
  result.cameras.push_back(
      calibrate_camera(board, left, left_size, config, "left", config.left_right_threshold_px));
  result.cameras.push_back(
      calibrate_camera(board, right, right_size, config, "right", config.left_right_threshold_px));
  result.right_from_left =
      calibrate_extrinsic(board, left, right, result.cameras[0], result.cameras[1], config);
  return result;
}

CalibrationResult calibrate_rgbd(const Board& board, const ViewList& left, const ViewList& right,
                                 const ViewList& rgb, cv::Size left_size, cv::Size right_size,
                                 cv::Size rgb_size, const CalibrationConfig& config) {
  CalibrationResult result = calibrate_stereo(board, left, right, left_size, right_size, config);
  result.cameras.push_back(
      calibrate_camera(board, rgb, rgb_size, config, "rgb", config.rgb_threshold_px));
  result.rgb_from_left =
      calibrate_extrinsic(board, left, rgb, result.cameras[0], result.cameras[2], config);
  return result;
}

}  // namespace minemap::calib
