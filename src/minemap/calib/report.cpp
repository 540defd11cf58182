#include "minemap/calib/report.hpp"

#include <algorithm>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "minemap/calib/rectification.hpp"

namespace minemap::calib {

namespace {

nlohmann::json transform_json(const Extrinsic& e) {
  const Eigen::Quaterniond& q = e.to_from_from.rotation();
  const Eigen::Vector3d& t = e.to_from_from.translation();
  return {{"from", e.from},
          {"to", e.to},
          {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}},
          {"translation_m", {t.x(), t.y(), t.z()}},
          {"baseline_m", t.norm()},
          {"rms_px", e.rms_px},
          {"pairs", e.pairs},
          {"epipolar_error_px", e.epipolar_error_px}};
}

nlohmann::json camera_json(const CameraCalibration& c) {
  const Distortion& d = c.camera.distortion;
  nlohmann::json views = nlohmann::json::array();
  for (const ViewResidual& v : c.views)
    views.push_back({{"name", v.name}, {"corners", v.corners}, {"rms_px", v.rms_px}});
  return {{"label", c.label},
          {"width", c.camera.width},
          {"height", c.camera.height},
          {"fx", c.camera.fx},
          {"fy", c.camera.fy},
          {"cx", c.camera.cx},
          {"cy", c.camera.cy},
          {"distortion", {d.k1, d.k2, d.p1, d.p2, d.k3}},
          {"rms_px", c.rms_px},
          {"threshold_px", c.threshold_px},
          {"passed", c.passed()},
          {"kept_trial", c.kept_trial},
          {"trial_rms_px", c.trial_rms_px},
          {"views", views}};
}

void write_extrinsic(cv::FileStorage& fs, const Extrinsic& e, const std::string& r_key,
                     const std::string& t_key) {
  cv::Mat r, t;
  cv::eigen2cv(e.to_from_from.rotation_matrix(), r);
  cv::eigen2cv(Eigen::Vector3d(e.to_from_from.translation()), t);
  fs << r_key << r << t_key << t;
}

}  // namespace

nlohmann::json calibration_json(const CalibrationResult& result) {
  nlohmann::json cameras = nlohmann::json::array();
  for (const CameraCalibration& c : result.cameras) cameras.push_back(camera_json(c));
  nlohmann::json out = {{"passed", result.passed()}, {"cameras", cameras}};
  if (result.right_from_left) out["right_from_left"] = transform_json(*result.right_from_left);
  if (result.rgb_from_left) out["rgb_from_left"] = transform_json(*result.rgb_from_left);
  return out;
}

std::string opencv_yaml(const CalibrationResult& result) {
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  const CameraCalibration& first = result.cameras.at(0);
  fs << "image_width" << first.camera.width << "image_height" << first.camera.height;
  if (!result.right_from_left) {
    fs << "flags" << 0 << "camera_matrix" << camera_matrix(first.camera)
       << "distortion_coefficients" << distortion_vector(first.camera) << "avg_reprojection_error"
       << first.rms_px;
    return fs.releaseAndGetString();
  }
  for (std::size_t i = 0; i < result.cameras.size(); ++i) {
    const std::string n = std::to_string(i + 1);
    fs << "M" + n << camera_matrix(result.cameras[i].camera) << "D" + n
       << distortion_vector(result.cameras[i].camera);
    fs << "avg_reprojection_error_" + result.cameras[i].label << result.cameras[i].rms_px;
  }
  write_extrinsic(fs, *result.right_from_left, "R", "T");
  const StereoRectification r = rectify_stereo(result.rig().stereo.value());
  fs << "R1" << r.r1 << "R2" << r.r2 << "P1" << r.p1 << "P2" << r.p2 << "Q" << r.q;
  if (result.rgb_from_left) write_extrinsic(fs, *result.rgb_from_left, "R_rgb", "T_rgb");
  return fs.releaseAndGetString();
}

cv::Mat residual_picture(const CameraCalibration& camera, double magnification) {
  cv::Mat image(camera.camera.height, camera.camera.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const double threshold = camera.threshold_px > 0.0 ? camera.threshold_px : 1.0;
  for (const ViewResidual& v : camera.views) {
    for (std::size_t i = 0; i < v.detected.size(); ++i) {
      const cv::Point2f e = v.detected[i] - v.reprojected[i];
      const double t = std::min(1.0, std::hypot(e.x, e.y) / threshold);
      const cv::Scalar color(0, 200 * (1.0 - t), 255 * t);
      const cv::Point2f from = v.detected[i];
      const cv::Point2f to = from + e * static_cast<float>(magnification);
      cv::circle(image, from, 2, cv::Scalar(128, 128, 128), cv::FILLED, cv::LINE_AA);
      cv::line(image, from, to, color, 1, cv::LINE_AA);
    }
  }
  const std::string caption = camera.label + ": RMS " + cv::format("%.3f", camera.rms_px) +
                              " px (threshold " + cv::format("%.3f", camera.threshold_px) +
                              "), residuals x" + cv::format("%.0f", magnification);
  cv::putText(image, caption, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0),
              1, cv::LINE_AA);
  return image;
}

}  // namespace minemap::calib
