#include "minemap/depth/depth_metrics.hpp"

#include <cmath>

#include "minemap/core/error.hpp"

namespace minemap::depth {

DepthAccuracy compare_depth(const cv::Mat& estimate_m, const cv::Mat& truth_m,
                            double bad_threshold_m) {
  if (estimate_m.size() != truth_m.size() || estimate_m.type() != CV_32FC1 ||
      truth_m.type() != CV_32FC1) {
    throw InputError("compare_depth: estimate and truth must be CV_32FC1 maps of equal size");
  }
  std::size_t truth_valid = 0, bad = 0;
  double abs_sum = 0.0, sq_sum = 0.0;
  DepthAccuracy a;
  for (int y = 0; y < truth_m.rows; ++y) {
    const float* e = estimate_m.ptr<float>(y);
    const float* t = truth_m.ptr<float>(y);
    for (int x = 0; x < truth_m.cols; ++x) {
      if (t[x] <= 0.0f) continue;
      ++truth_valid;
      if (e[x] <= 0.0f) continue;
      const double error = std::abs(static_cast<double>(e[x]) - t[x]);
      abs_sum += error;
      sq_sum += error * error;
      bad += error > bad_threshold_m;
      ++a.compared;
    }
  }
  if (truth_valid) a.fill_rate = static_cast<double>(a.compared) / static_cast<double>(truth_valid);
  if (a.compared) {
    const auto n = static_cast<double>(a.compared);
    a.mae_m = abs_sum / n;
    a.rmse_m = std::sqrt(sq_sum / n);
    a.bad_rate = static_cast<double>(bad) / n;
  }
  return a;
}

DisparityAccuracy compare_disparity(const cv::Mat& estimate_px, const cv::Mat& truth,
                                    double truth_scale) {
  if (estimate_px.size() != truth.size() || estimate_px.type() != CV_32FC1 ||
      truth.channels() != 1) {
    throw InputError(
        "compare_disparity: estimate must be CV_32FC1 and truth one channel, of equal size");
  }
  cv::Mat truth_px;
  truth.convertTo(truth_px, CV_32F, truth_scale);
  std::size_t truth_valid = 0, compared = 0, bad1 = 0, bad2 = 0;
  double abs_sum = 0.0;
  for (int y = 0; y < truth_px.rows; ++y) {
    const float* e = estimate_px.ptr<float>(y);
    const float* t = truth_px.ptr<float>(y);
    for (int x = 0; x < truth_px.cols; ++x) {
      if (t[x] <= 0.0f) continue;
      ++truth_valid;
      if (e[x] <= 0.0f) continue;
      const double error = std::abs(static_cast<double>(e[x]) - t[x]);
      ++compared;
      abs_sum += error;
      bad1 += error > 1.0;
      bad2 += error > 2.0;
    }
  }
  DisparityAccuracy a;
  if (!truth_valid) return a;
  const auto all = static_cast<double>(truth_valid);
  a.density = static_cast<double>(compared) / all;
  a.bad1_all = static_cast<double>(bad1 + (truth_valid - compared)) / all;
  a.bad2_all = static_cast<double>(bad2 + (truth_valid - compared)) / all;
  if (compared) {
    a.bad1 = static_cast<double>(bad1) / static_cast<double>(compared);
    a.bad2 = static_cast<double>(bad2) / static_cast<double>(compared);
    a.mae_px = abs_sum / static_cast<double>(compared);
  }
  return a;
}

}  // namespace minemap::depth
