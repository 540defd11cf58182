#include "minemap/pipeline/map_images.hpp"

#include <tbb/parallel_for.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "minemap/core/error.hpp"

namespace minemap::pipeline {

Eigen::AlignedBox2d map_extent(const occupancy::OccupancyMap& map) {
  Eigen::AlignedBox2d box;
  const double block_m = map.resolution() * occupancy::kBlockEdge;
  for (std::size_t i = 0; i < map.block_count(); ++i) {
    const occupancy::VoxelKey b = map.block(i).block;
    box.extend(Eigen::Vector2d(b.x, b.y) * block_m);
    box.extend(Eigen::Vector2d(b.x + 1, b.y + 1) * block_m);
  }
  return box;
}

cv::Mat render_occupancy_slice(const occupancy::OccupancyMap& map, double z_m,
                               const Eigen::AlignedBox2d& extent, const Trajectory& trajectory,
                               const std::string& title, int max_pixels) {
  if (extent.isEmpty()) return cv::Mat(64, 64, CV_8UC3, cv::Scalar(128, 128, 128));
  const double res = map.resolution();
  // Whole voxels per pixel for large maps, whole pixels per voxel (up to 6) for small ones.
  const double voxels = extent.sizes().maxCoeff() / res;
  const double pixel_m = voxels > max_pixels
                             ? res * std::ceil(voxels / max_pixels)
                             : res / std::clamp(std::floor(max_pixels / voxels), 1.0, 6.0);
  const int width = static_cast<int>(std::ceil(extent.sizes().x() / pixel_m));
  const int height = static_cast<int>(std::ceil(extent.sizes().y() / pixel_m));
  constexpr int kHeader = 28;
  cv::Mat image(height + kHeader, width, CV_8UC3, cv::Scalar(255, 255, 255));
  tbb::parallel_for(0, height, [&](int row) {
    for (int col = 0; col < width; ++col) {
      const Eigen::Vector3d p(extent.min().x() + (col + 0.5) * pixel_m,
                              extent.max().y() - (row + 0.5) * pixel_m, z_m);
      const occupancy::VoxelState s = map.state(p);
      const cv::Vec3b colour = s == occupancy::VoxelState::kOccupied ? cv::Vec3b(60, 50, 40)
                               : s == occupancy::VoxelState::kFree   ? cv::Vec3b(225, 245, 230)
                                                                     : cv::Vec3b(170, 170, 170);
      image.at<cv::Vec3b>(row + kHeader, col) = colour;
    }
  });
  const auto to_pixel = [&](const Eigen::Vector3d& p) {
    return cv::Point(static_cast<int>((p.x() - extent.min().x()) / pixel_m),
                     kHeader + static_cast<int>((extent.max().y() - p.y()) / pixel_m));
  };
  for (std::size_t i = 1; i < trajectory.size(); ++i) {
    cv::line(image, to_pixel(trajectory[i - 1].world_from_camera.translation()),
             to_pixel(trajectory[i].world_from_camera.translation()), cv::Scalar(200, 80, 20), 2,
             cv::LINE_AA);
  }
  const double bar_m = std::pow(10.0, std::floor(std::log10(std::max(1.0, width * pixel_m / 4))));
  const int bar = static_cast<int>(bar_m / pixel_m);
  cv::line(image, cv::Point(10, kHeader + height - 12), cv::Point(10 + bar, kHeader + height - 12),
           cv::Scalar(0, 0, 0), 3);
  cv::putText(image, cv::format("%.0f m", bar_m), cv::Point(14 + bar, kHeader + height - 6),
              cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(image, title, cv::Point(8, 19), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0),
              1, cv::LINE_AA);
  return image;
}

std::vector<unsigned char> png_bytes(const cv::Mat& image) {
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", image, bytes)) throw InputError("could not encode a PNG image");
  return bytes;
}

}  // namespace minemap::pipeline
