#pragma once
// Depth and disparity maps against ground truth: how much is valid and how much is right.

#include <opencv2/core.hpp>

namespace minemap::depth {

struct DepthAccuracy {
  double fill_rate = 0.0;  // valid estimates / valid truth pixels
  double mae_m = 0.0;      // over pixels valid in both
  double rmse_m = 0.0;
  double bad_rate = 0.0;  // |error| > bad_threshold_m among pixels valid in both
  std::size_t compared = 0;
};

// Both CV_32FC1 metres, 0 = invalid.
[[nodiscard]] DepthAccuracy compare_depth(const cv::Mat& estimate_m, const cv::Mat& truth_m,
                                          double bad_threshold_m);

struct DisparityAccuracy {
  double density = 0.0;                   // valid estimates / valid truth pixels
  double bad1 = 0.0, bad2 = 0.0;          // |error| > 1 px, > 2 px among pixels valid in both
  double bad1_all = 0.0, bad2_all = 0.0;  // the same with missing estimates counted as bad
  double mae_px = 0.0;
};

// CV_32FC1 estimate; truth of any depth (0 = unknown) scaled by truth_scale to pixels.
[[nodiscard]] DisparityAccuracy compare_disparity(const cv::Mat& estimate_px, const cv::Mat& truth,
                                                  double truth_scale = 1.0);

}  // namespace minemap::depth
