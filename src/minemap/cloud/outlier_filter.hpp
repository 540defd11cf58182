#pragma once
// Statistical outlier removal (as PCL's StatisticalOutlierRemoval): a point is
// kept when its mean distance to its k nearest neighbours is at most
// mean + std_ratio * stddev of that quantity over the whole cloud.

#include "minemap/geometry/point_cloud.hpp"

namespace minemap::cloud {

struct OutlierFilterConfig {
  int neighbors = 20;      // k, PCL's common setting
  double std_ratio = 2.0;  // PCL's common setting
};

[[nodiscard]] PointCloud remove_statistical_outliers(const PointCloud& cloud,
                                                     const OutlierFilterConfig& config = {});

}  // namespace minemap::cloud
