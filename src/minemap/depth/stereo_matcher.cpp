#include "minemap/depth/stereo_matcher.hpp"

#include <tbb/parallel_for.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "minemap/core/error.hpp"

namespace minemap::depth {

namespace {

void validate(const StereoMatcherConfig& c) {
  if (c.num_disparities <= 0 || c.num_disparities % 16 != 0) {
    throw InputError("stereo matcher: num_disparities " + std::to_string(c.num_disparities) +
                     " must be a positive multiple of 16");
  }
  if (c.block_size < 1 || c.block_size % 2 == 0 || c.block_size > 21) {
    throw InputError("stereo matcher: block_size " + std::to_string(c.block_size) +
                     " must be odd, 1 to 21");
  }
  if (c.subpixel_levels != 16 && c.subpixel_levels != 32) {
    throw InputError("stereo matcher: subpixel_levels " + std::to_string(c.subpixel_levels) +
                     " must be 16 or 32");
  }
  if (c.uniqueness_ratio < 0 || c.uniqueness_ratio > 100) {
    throw InputError("stereo matcher: uniqueness_ratio " + std::to_string(c.uniqueness_ratio) +
                     " must be 0 to 100");
  }
}

cv::Mat to_gray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

}  // namespace

StereoMatcher::StereoMatcher(StereoMatcherConfig config) : config_(config) {
  validate(config_);
  const int range = config_.num_disparities * (config_.extended_disparity ? 2 : 1);
  const int area = config_.block_size * config_.block_size;
  sgbm_ = cv::StereoSGBM::create(
      config_.min_disparity, range, config_.block_size, config_.p1 * area, config_.p2 * area,
      /*disp12MaxDiff=*/-1, config_.pre_filter_cap, config_.uniqueness_ratio,
      /*speckleWindowSize=*/0, /*speckleRange=*/0,
      config_.full_dp ? cv::StereoSGBM::MODE_HH : cv::StereoSGBM::MODE_SGBM_3WAY);
}

cv::Mat StereoMatcher::raw_disparity(const cv::Mat& left, const cv::Mat& right) {
  cv::Mat fixed_point, disparity;
  sgbm_->compute(left, right, fixed_point);
  fixed_point.convertTo(disparity, CV_32F,
                        1.0 / static_cast<double>(cv::StereoMatcher::DISP_SCALE));
  cv::threshold(disparity, disparity, 0.0, 0.0, cv::THRESH_TOZERO);  // SGBM marks invalid below min
  return disparity;
}

cv::Mat StereoMatcher::disparity(const cv::Mat& left, const cv::Mat& right) {
  if (left.empty() || left.size() != right.size() || left.type() != right.type()) {
    throw InputError(
        "stereo matcher: the left and right images must be non-empty and of equal size and type");
  }
  const cv::Mat left_gray = to_gray(left), right_gray = to_gray(right);
  cv::Mat disparity = raw_disparity(left_gray, right_gray);
  if (config_.left_right_check) {
    // The right view's disparity is the left matcher run on the mirrored, swapped pair.
    cv::Mat left_flipped, right_flipped;
    cv::flip(left_gray, left_flipped, 1);
    cv::flip(right_gray, right_flipped, 1);
    cv::Mat right_disparity;
    cv::flip(raw_disparity(right_flipped, left_flipped), right_disparity, 1);
    const int range =
        config_.min_disparity + config_.num_disparities * (config_.extended_disparity ? 2 : 1);
    left_right_check(disparity, right_disparity, config_.left_right_max_diff_px,
                     left_gray.cols - range);
  }
  if (config_.subpixel_levels == 32) {
    refine_subpixel(disparity, left_gray, right_gray, config_.block_size, config_.subpixel_levels);
  }
  return disparity;
}

void left_right_check(cv::Mat& left_disparity, const cv::Mat& right_disparity, float max_diff_px,
                      int right_valid_until_x) {
  tbb::parallel_for(0, left_disparity.rows, [&](int y) {
    float* d = left_disparity.ptr<float>(y);
    const float* r = right_disparity.ptr<float>(y);
    for (int x = 0; x < left_disparity.cols; ++x) {
      if (d[x] <= 0.0f) continue;
      const int xr = static_cast<int>(std::lround(x - d[x]));
      if (xr > right_valid_until_x) continue;  // the right matcher had no range there
      if (xr < 0 || r[xr] <= 0.0f || std::abs(r[xr] - d[x]) > max_diff_px) d[x] = 0.0f;
    }
  });
}

void refine_subpixel(cv::Mat& disparity, const cv::Mat& left_gray, const cv::Mat& right_gray,
                     int block_size, int levels) {
  const int half = block_size / 2;
  const int rows = disparity.rows, cols = disparity.cols;
  tbb::parallel_for(half, rows - half, [&](int y) {
    float* d = disparity.ptr<float>(y);
    for (int x = half; x < cols - half; ++x) {
      if (d[x] <= 0.0f) continue;
      const int d0 = static_cast<int>(std::lround(d[x]));
      if (x - d0 - 1 - half < 0 || d0 < 1) continue;
      int cost[3] = {0, 0, 0};
      for (int dy = -half; dy <= half; ++dy) {
        const uchar* l = left_gray.ptr<uchar>(y + dy) + x - half;
        const uchar* r = right_gray.ptr<uchar>(y + dy) + x - half - d0 + 1;  // at d0 - 1
        for (int i = 0; i < block_size; ++i) {
          const int value = l[i];
          cost[0] += std::abs(value - r[i]);
          cost[1] += std::abs(value - r[i - 1]);
          cost[2] += std::abs(value - r[i - 2]);
        }
      }
      // cost[0] at d0 - 1, cost[1] at d0, cost[2] at d0 + 1.
      const int denominator = cost[0] - 2 * cost[1] + cost[2];
      if (cost[1] > cost[0] || cost[1] > cost[2] || denominator <= 0)
        continue;  // keep SGBM's value
      const float offset =
          0.5f * static_cast<float>(cost[0] - cost[2]) / static_cast<float>(denominator);
      d[x] = static_cast<float>(d0) +
             std::round(offset * static_cast<float>(levels)) / static_cast<float>(levels);
    }
  });
}

cv::Mat disparity_to_depth(const cv::Mat& disparity_px, double fx, double baseline_m) {
  cv::Mat depth(disparity_px.size(), CV_32FC1);
  const float numerator = static_cast<float>(fx * baseline_m);
  tbb::parallel_for(0, disparity_px.rows, [&](int y) {
    const float* d = disparity_px.ptr<float>(y);
    float* z = depth.ptr<float>(y);
    for (int x = 0; x < disparity_px.cols; ++x) z[x] = d[x] > 0.0f ? numerator / d[x] : 0.0f;
  });
  return depth;
}

}  // namespace minemap::depth
