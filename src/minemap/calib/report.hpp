#pragma once
// What a calibration tells its user: a JSON report (per camera and per view), an
// OpenCV-FileStorage YAML (the keys OpenCV's calibration samples write) and a picture of
// the residuals.

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>

#include "minemap/calib/calibration.hpp"

namespace minemap::calib {

// {"passed", "cameras": [{label, fx, fy, cx, cy, distortion, rms_px, threshold_px, passed,
// kept_trial, trial_rms_px, views: [{name, corners, rms_px}]}], "right_from_left",
// "rgb_from_left"}.
[[nodiscard]] nlohmann::json calibration_json(const CalibrationResult& result);

// Mono: image_width, image_height, camera_matrix, distortion_coefficients,
// avg_reprojection_error (as OpenCV's calibrate_camera_charuco). Stereo adds M1 D1 M2 D2 R T
// R1 R2 P1 P2 Q (as OpenCV's stereo_calib); RGB-D adds M3 D3 R_rgb T_rgb.
[[nodiscard]] std::string opencv_yaml(const CalibrationResult& result);

// Every corner's residual as a line from the detected corner, magnified, on a white image of
// the camera's size, coloured from green (0 px) to red (>= threshold), CV_8UC3.
[[nodiscard]] cv::Mat residual_picture(const CameraCalibration& camera,
                                       double magnification = 20.0);

}  // namespace minemap::calib
