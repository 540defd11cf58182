#pragma once
// A synthetic RunReport for the report tests: a helix trajectory inside a coloured tube
// (a roadway along x), a few hundred floor voxels, a planned path and the APE between an
// estimate and its ground truth.

#include <cmath>
#include <numbers>
#include <opencv2/imgcodecs.hpp>

#include "minemap/report/run_report.hpp"

namespace minemap::test {

inline Trajectory helix(std::size_t poses, double drift_m_per_s) {
  Trajectory trajectory;
  for (std::size_t i = 0; i < poses; ++i) {
    const double t = 0.1 * static_cast<double>(i);
    const Eigen::Vector3d position(0.5 * t + drift_m_per_s * t, 0.8 * std::cos(t),
                                   0.8 * std::sin(t) + drift_m_per_s * t);
    trajectory.push_back({t, Rigid3d(Eigen::Quaterniond::Identity(), position)});
  }
  return trajectory;
}

inline PointCloud tube(std::size_t rings, std::size_t per_ring, double length_m, double radius_m) {
  PointCloud cloud;
  for (std::size_t i = 0; i < rings; ++i) {
    const double x = length_m * static_cast<double>(i) / static_cast<double>(rings - 1);
    for (std::size_t j = 0; j < per_ring; ++j) {
      const double a = 2.0 * std::numbers::pi * static_cast<double>(j) / per_ring;
      cloud.points.emplace_back(x, radius_m * std::cos(a), radius_m * std::sin(a));
      const auto shade = static_cast<std::uint8_t>(120 + 100 * (0.5 + 0.5 * std::sin(a)));
      cloud.colors.push_back({shade, static_cast<std::uint8_t>(90 + 60 * std::cos(a)), 70});
    }
  }
  return cloud;
}

inline report::RunReport synthetic_report() {
  using report::Image;
  report::RunReport r;
  r.title = "Synthetic helix in a tube";
  r.facts = {{"frames", "200"}, {"ATE RMSE", "0.042 m"}, {"map points", "4800"}};
  r.warnings = {"loop closing skipped: no loop in this course"};
  r.groundtruth = helix(200, 0.0);
  r.estimate = helix(200, 0.004);
  for (std::size_t i = 0; i < r.estimate.size(); ++i) {
    const double error = (r.estimate[i].world_from_camera.translation() -
                          r.groundtruth[i].world_from_camera.translation())
                             .norm();
    r.ape_over_time.emplace_back(r.estimate[i].timestamp_s, error);
  }
  r.timings = {{"load", 0.8, 0, 0, 0, 0}, {"track", 12.4, 200, 58.1, 91.0, 140.2}};
  r.tables.push_back({"Accuracy", {"metric", "value"}, {{"ATE RMSE (m)", "0.042"}}, ""});
  r.dense_cloud = tube(80, 60, 10.0, 2.0);
  r.voxel_size_m = 0.25;
  for (int ix = 0; ix < 40; ++ix) {
    for (int iy = -4; iy <= 4; ++iy) {
      r.occupied_voxels.emplace_back(0.25f * ix, 0.25f * iy, -1.9f);
    }
  }
  for (int i = 0; i <= 20; ++i) r.path.emplace_back(0.5 * i, 0.0, -1.0);
  cv::Mat slice(120, 240, CV_8UC3);
  for (int y = 0; y < slice.rows; ++y) {
    for (int x = 0; x < slice.cols; ++x) slice.at<cv::Vec3b>(y, x) = cv::Vec3b(x, y * 2, 128);
  }
  Image image{"Top-view slice", "Occupancy at z = 0 m (synthetic gradient).", {}};
  cv::imencode(".png", slice, image.png);
  r.images.push_back(std::move(image));
  r.run_json = {{"command", "run"}, {"frames", 200}};
  return r;
}

}  // namespace minemap::test
