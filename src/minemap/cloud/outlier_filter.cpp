#include "minemap/cloud/outlier_filter.hpp"

#include <tbb/parallel_for.h>

#include <cmath>
#include <string>

#include "minemap/cloud/nearest_neighbors.hpp"
#include "minemap/core/error.hpp"

namespace minemap::cloud {

PointCloud remove_statistical_outliers(const PointCloud& cloud, const OutlierFilterConfig& config) {
  if (config.neighbors < 1) {
    throw InputError("outlier filter: neighbours " + std::to_string(config.neighbors) +
                     " must be at least 1");
  }
  cloud.validate();
  if (cloud.size() <= static_cast<std::size_t>(config.neighbors)) return cloud;
  const NearestNeighbors index(cloud.points);
  std::vector<double> mean_distance(cloud.size());
  const std::size_t k = static_cast<std::size_t>(config.neighbors) + 1;  // includes the point
  tbb::parallel_for(std::size_t{0}, cloud.size(), [&](std::size_t i) {
    const auto neighbors = index.nearest(cloud.points[i], k);
    double sum = 0.0;
    for (std::size_t j = 1; j < neighbors.size(); ++j) sum += neighbors[j].distance_m;
    mean_distance[i] = sum / static_cast<double>(neighbors.size() - 1);
  });
  double mean = 0.0, squares = 0.0;
  for (double d : mean_distance) mean += d;
  mean /= static_cast<double>(mean_distance.size());
  for (double d : mean_distance) squares += (d - mean) * (d - mean);
  const double stddev = std::sqrt(squares / static_cast<double>(mean_distance.size() - 1));
  const double threshold = mean + config.std_ratio * stddev;

  PointCloud kept;
  kept.reserve(cloud.size(), cloud.has_colors(), cloud.has_normals());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (mean_distance[i] > threshold) continue;
    kept.points.push_back(cloud.points[i]);
    if (cloud.has_colors()) kept.colors.push_back(cloud.colors[i]);
    if (cloud.has_normals()) kept.normals.push_back(cloud.normals[i]);
  }
  return kept;
}

}  // namespace minemap::cloud
