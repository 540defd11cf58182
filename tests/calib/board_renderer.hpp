#pragma once
// Test helper: renders a calibration board seen by a distorted pinhole camera, supersampled,
// so that calibration can be checked against known intrinsics, distortion and poses.

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "minemap/calib/board.hpp"
#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/rigid3.hpp"

namespace minemap::test {

// The camera the synthetic calibration views are rendered with: known intrinsics
// and a mild Brown-Conrady distortion.
inline PinholeCamera synthetic_camera() {
  PinholeCamera c;
  c.width = 640;
  c.height = 480;
  c.fx = 520.0;
  c.fy = 515.0;
  c.cx = 322.3;
  c.cy = 238.7;
  c.distortion = {-0.12, 0.06, 0.0008, -0.0005, 0.0};
  return c;
}

class BoardRenderer {
 public:
  BoardRenderer(const calib::Board& board, const PinholeCamera& camera, int supersampling = 3)
      : raster_(calib::render_board_exact(board)), camera_(camera), samples_(supersampling) {
    // Undistorted rays of every sub-pixel sample, computed once per camera.
    rays_.create(camera.height * samples_, camera.width * samples_, CV_64FC2);
    tbb::parallel_for(0, rays_.rows, [&](int row) {
      for (int col = 0; col < rays_.cols; ++col) {
        const Eigen::Vector2d pixel((col + 0.5) / samples_ - 0.5, (row + 0.5) / samples_ - 0.5);
        const Eigen::Vector3d ray = camera_.ray(pixel);
        rays_.at<cv::Vec2d>(row, col) = cv::Vec2d(ray.x(), ray.y());
      }
    });
  }

  // CV_8UC1; the board sits on white paper one square wide, on a grey background.
  [[nodiscard]] cv::Mat render(const Rigid3d& camera_from_board, double noise_sigma = 1.0,
                               unsigned seed = 0) const {
    const Eigen::Matrix3d board_from_camera_rotation =
        camera_from_board.rotation_matrix().transpose();
    const Eigen::Vector3d origin_board =
        board_from_camera_rotation * -camera_from_board.translation();
    cv::Mat sum(camera_.height, camera_.width, CV_32FC1, cv::Scalar(0));
    const double mpp = raster_.metres_per_pixel;
    const double paper = 1.0 / (samples_ * samples_);
    tbb::parallel_for(0, camera_.height, [&](int v) {
      for (int u = 0; u < camera_.width; ++u) {
        float total = 0.0f;
        for (int sy = 0; sy < samples_; ++sy) {
          for (int sx = 0; sx < samples_; ++sx) {
            const cv::Vec2d r = rays_.at<cv::Vec2d>(v * samples_ + sy, u * samples_ + sx);
            const Eigen::Vector3d direction =
                board_from_camera_rotation * Eigen::Vector3d(r[0], r[1], 1.0);
            total += static_cast<float>(paper * shade(origin_board, direction, mpp));
          }
        }
        sum.at<float>(v, u) = total;
      }
    });
    cv::Mat image;
    cv::GaussianBlur(sum, sum, cv::Size(0, 0), 0.5);
    if (noise_sigma > 0.0) {
      cv::Mat noise(sum.size(), CV_32FC1);
      cv::RNG rng(seed);
      rng.fill(noise, cv::RNG::NORMAL, 0.0, noise_sigma);
      sum += noise;
    }
    sum.convertTo(image, CV_8UC1);
    return image;
  }

 private:
  double shade(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double mpp) const {
    if (std::abs(direction.z()) < 1e-12) return 128.0;
    const double lambda = -origin.z() / direction.z();
    if (lambda <= 0.0) return 128.0;
    const Eigen::Vector3d p = origin + lambda * direction;
    const double col = p.x() / mpp, row = p.y() / mpp;
    const double margin = raster_.image.cols / 5.0;
    if (col < 0 || row < 0 || col >= raster_.image.cols || row >= raster_.image.rows) {
      const bool on_paper = col > -margin && row > -margin && col < raster_.image.cols + margin &&
                            row < raster_.image.rows + margin;
      return on_paper ? 235.0 : 110.0;
    }
    return raster_.image.at<uchar>(static_cast<int>(row), static_cast<int>(col)) < 128 ? 20.0
                                                                                       : 235.0;
  }

  calib::BoardRaster raster_;
  PinholeCamera camera_;
  int samples_;
  cv::Mat rays_;
};

// A board pose: its centre at centre_camera [m], tilted by the angles [rad] about x, y, z.
inline Rigid3d board_pose(const calib::Board& board, const Eigen::Vector3d& centre_camera,
                          double rx, double ry, double rz) {
  const Eigen::Quaterniond rotation = Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
                                      Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX());
  const cv::Size2d size = board.size_m();
  const Eigen::Vector3d centre_board(size.width / 2, size.height / 2, 0.0);
  return Rigid3d(rotation, centre_camera - rotation * centre_board);
}

}  // namespace minemap::test
