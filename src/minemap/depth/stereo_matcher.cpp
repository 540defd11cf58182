#include "minemap/depth/stereo_matcher.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <array>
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
  if (c.left_right_downscale != 1 && c.left_right_downscale != 2) {
    throw InputError("stereo matcher: left_right_downscale " +
                     std::to_string(c.left_right_downscale) + " must be 1 or 2");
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

cv::Ptr<cv::StereoSGBM> create_sgbm(const StereoMatcherConfig& c, int min_disparity, int range,
                                    int block_size) {
  const int area = block_size * block_size;
  return cv::StereoSGBM::create(
      min_disparity, range, block_size, c.p1 * area, c.p2 * area, /*disp12MaxDiff=*/-1,
      c.pre_filter_cap, c.uniqueness_ratio, /*speckleWindowSize=*/0, /*speckleRange=*/0,
      c.full_dp ? cv::StereoSGBM::MODE_HH : cv::StereoSGBM::MODE_SGBM_3WAY);
}

cv::Mat raw_disparity(cv::StereoSGBM& sgbm, const cv::Mat& left, const cv::Mat& right) {
  cv::Mat fixed_point, disparity;
  sgbm.compute(left, right, fixed_point);
  fixed_point.convertTo(disparity, CV_32F,
                        1.0 / static_cast<double>(cv::StereoMatcher::DISP_SCALE));
  cv::threshold(disparity, disparity, 0.0, 0.0, cv::THRESH_TOZERO);  // SGBM marks invalid below min
  return disparity;
}

int round_up_16(int value) { return (value + 15) / 16 * 16; }

// Sums of absolute differences between the block x0..x0+size-1, y0..y0+size-1 of the left
// image and the right image's block at xr (disparity d - 1), xr - 1 (d) and xr - 2 (d + 1).
std::array<int, 3> block_costs(const cv::Mat& left, const cv::Mat& right, int x0, int y0, int xr,
                               int size) {
  std::array<int, 3> cost = {0, 0, 0};
#if defined(__SSE2__)
  // Eight bytes a row in one SAD instruction; the block's columns masked, the loads kept inside
  // the row.
  if (size <= 8 && x0 + 8 <= left.cols && xr + 8 <= right.cols) {
    const __m128i mask = _mm_srli_epi64(_mm_set1_epi32(-1), 8 * (8 - size));
    __m128i sum0 = _mm_setzero_si128(), sum1 = sum0, sum2 = sum0;
    for (int dy = 0; dy < size; ++dy) {
      const uchar* l = left.ptr<uchar>(y0 + dy) + x0;
      const uchar* r = right.ptr<uchar>(y0 + dy) + xr;
      const __m128i lv = _mm_and_si128(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(l)), mask);
      const auto sad = [&](const uchar* p) {
        return _mm_sad_epu8(
            lv, _mm_and_si128(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p)), mask));
      };
      sum0 = _mm_add_epi64(sum0, sad(r));
      sum1 = _mm_add_epi64(sum1, sad(r - 1));
      sum2 = _mm_add_epi64(sum2, sad(r - 2));
    }
    return {_mm_cvtsi128_si32(sum0), _mm_cvtsi128_si32(sum1), _mm_cvtsi128_si32(sum2)};
  }
#endif
  for (int dy = 0; dy < size; ++dy) {
    const uchar* l = left.ptr<uchar>(y0 + dy) + x0;
    const uchar* r = right.ptr<uchar>(y0 + dy) + xr;
    for (int i = 0; i < size; ++i) {
      const int value = l[i];
      cost[0] += std::abs(value - r[i]);
      cost[1] += std::abs(value - r[i - 1]);
      cost[2] += std::abs(value - r[i - 2]);
    }
  }
  return cost;
}

SgmConfig own_config(const StereoMatcherConfig& c, int range) {
  SgmConfig s;
  s.num_disparities = range;
  s.block_size = c.block_size;
  s.p1 = c.p1 * c.block_size * c.block_size;
  s.p2 = c.p2 * c.block_size * c.block_size;
  s.uniqueness_ratio = c.uniqueness_ratio;
  s.pre_filter_cap = c.pre_filter_cap;
  s.left_right_check = false;  // the check below, on a right-referenced match, is stronger
  s.subpixel_levels = 16;      // then the block-SAD parabola to 1/32 px, as after OpenCV's
  return s;
}

}  // namespace

StereoMatcher::StereoMatcher(StereoMatcherConfig config) : config_(config) {
  validate(config_);
  if (config_.own_sgm) {
    if (config_.min_disparity != 0 || !sgm_supports(own_config(config_, range()))) {
      throw InputError(
          "stereo matcher: our SGM needs min_disparity 0 and a block of at most 7 "
          "px (got " +
          std::to_string(config_.min_disparity) + ", " + std::to_string(config_.block_size) + ")");
    }
    own_ = std::make_unique<SemiGlobalMatcher>(own_config(config_, range()));
  } else {
    sgbm_ = create_sgbm(config_, config_.min_disparity, range(), config_.block_size);
  }
  if (config_.left_right_check) {
    const int scale = config_.left_right_downscale;
    // The block keeps its footprint in the scene: 5 px at full resolution is 3 at half.
    const int block = std::max(1, (config_.block_size / scale) | 1);
    sgbm_right_ = create_sgbm(config_, config_.min_disparity / scale,
                              round_up_16((range() + scale - 1) / scale), block);
  }
}

int StereoMatcher::range() const {
  return config_.num_disparities * (config_.extended_disparity ? 2 : 1);
}

cv::Mat StereoMatcher::right_disparity(const cv::Mat& left_gray, const cv::Mat& right_gray) {
  // The right view's disparity is the matcher run on the mirrored, swapped pair.
  const int scale = config_.left_right_downscale;
  cv::Mat left_flipped, right_flipped;
  cv::flip(left_gray, left_flipped, 1);
  cv::flip(right_gray, right_flipped, 1);
  if (scale > 1) {
    const cv::Size small(left_gray.cols / scale, left_gray.rows / scale);
    cv::resize(left_flipped, left_flipped, small, 0.0, 0.0, cv::INTER_AREA);
    cv::resize(right_flipped, right_flipped, small, 0.0, 0.0, cv::INTER_AREA);
  }
  cv::Mat flipped = raw_disparity(*sgbm_right_, right_flipped, left_flipped), disparity;
  cv::flip(flipped, disparity, 1);
  if (scale > 1) disparity *= static_cast<double>(scale);  // in full-resolution pixels
  return disparity;
}

cv::Mat StereoMatcher::left_disparity(const cv::Mat& left_gray, const cv::Mat& right_gray) {
  return own_ ? own_->compute(left_gray, right_gray) : raw_disparity(*sgbm_, left_gray, right_gray);
}

cv::Mat StereoMatcher::disparity(const cv::Mat& left, const cv::Mat& right) {
  if (left.empty() || left.size() != right.size() || left.type() != right.type()) {
    throw InputError(
        "stereo matcher: the left and right images must be non-empty and of equal size and type");
  }
  const cv::Mat left_gray = to_gray(left), right_gray = to_gray(right);
  cv::Mat disparity, right_view;
  if (config_.left_right_check) {
    // Two matchers, each with its own work buffers, on the two cores.
    tbb::parallel_invoke([&] { disparity = left_disparity(left_gray, right_gray); },
                         [&] { right_view = right_disparity(left_gray, right_gray); });
    const int scale = config_.left_right_downscale;
    left_right_check(disparity, right_view,
                     std::max(config_.left_right_max_diff_px, static_cast<float>(scale)),
                     left_gray.cols - (config_.min_disparity + range()) - (scale - 1));
  } else {
    disparity = left_disparity(left_gray, right_gray);
  }
  if (config_.subpixel_levels == 32) {
    refine_subpixel(disparity, left_gray, right_gray, config_.block_size, config_.subpixel_levels);
  }
  return disparity;
}

void left_right_check(cv::Mat& left_disparity, const cv::Mat& right_disparity, float max_diff_px,
                      int right_valid_until_x) {
  const int cols = left_disparity.cols, right_cols = right_disparity.cols;
  const int scale = right_cols == cols ? 1 : cols / std::max(right_cols, 1);
  if (right_disparity.rows * scale > left_disparity.rows || right_cols * scale > cols ||
      (scale != 1 && right_disparity.rows != left_disparity.rows / scale)) {
    throw InputError("left-right check: right disparity " + std::to_string(right_cols) + "x" +
                     std::to_string(right_disparity.rows) + " does not fit the left's " +
                     std::to_string(cols) + "x" + std::to_string(left_disparity.rows));
  }
  tbb::parallel_for(0, left_disparity.rows, [&](int y) {
    float* d = left_disparity.ptr<float>(y);
    // A coarser right map: the pixel it covers (nearest neighbour, as an upsampling would).
    const float* r = right_disparity.ptr<float>(
        std::min(right_disparity.rows - 1, y * right_disparity.rows / left_disparity.rows));
    for (int x = 0; x < cols; ++x) {
      if (d[x] <= 0.0f) continue;
      const float xr_rounded = static_cast<float>(x) - d[x] + 0.5f;
      const int xr = static_cast<int>(xr_rounded);  // truncation: rounds where non-negative
      if (xr > right_valid_until_x) continue;       // the right matcher had no range there
      if (xr_rounded < 0.0f) {
        d[x] = 0.0f;
        continue;
      }
      const float right = r[std::min(right_cols - 1, xr * right_cols / cols)];
      if (right <= 0.0f || std::abs(right - d[x]) > max_diff_px) d[x] = 0.0f;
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
      const int d0 = static_cast<int>(d[x] + 0.5f);
      if (x - d0 - 1 - half < 0 || d0 < 1) continue;
      // cost[0] at d0 - 1, cost[1] at d0, cost[2] at d0 + 1.
      const std::array<int, 3> cost =
          block_costs(left_gray, right_gray, x - half, y - half, x - half - d0 + 1, block_size);
      const int denominator = cost[0] - 2 * cost[1] + cost[2];
      if (cost[1] > cost[0] || cost[1] > cost[2] || denominator <= 0)
        continue;  // keep SGBM's value
      // offset = (c0 - c2) / (2 denominator), |offset| <= 1/2, rounded half away from zero to
      // 1/levels px in integers.
      const int numerator = levels * (cost[0] - cost[2]), twice = 2 * denominator;
      const int steps = numerator >= 0 ? (2 * numerator + twice) / (2 * twice)
                                       : -((-2 * numerator + twice) / (2 * twice));
      d[x] = static_cast<float>(d0) + static_cast<float>(steps) / static_cast<float>(levels);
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
