#include "minemap/slam/dust_filter.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "minemap/core/simd_clones.hpp"

namespace minemap::slam {

namespace {

// A positive, finite depth (NaN fails both comparisons), without branches.
MINEMAP_INLINE bool valid_depth(float d) {
  return (d > 0.0f) & (d <= std::numeric_limits<float>::max());
}

// One 8-neighbour n of depth d: counted when valid, and as not far when d is not well in
// front of it.
MINEMAP_INLINE void count_neighbour(float d, float n, float near_ratio, int& valid, int& not_far) {
  const bool ok = valid_depth(n);
  valid += ok ? 1 : 0;
  not_far += (ok & (d >= near_ratio * n)) ? 1 : 0;
}

// Row v's specks: a valid depth with at least 5 valid 8-neighbours, at most one of which it is
// not well in front of (d >= near_ratio * neighbour). Branch-free, so that it vectorises; built
// for AVX2 and the baseline.
MINEMAP_CLONES void find_specks_in_row(const float* up, const float* row, const float* down,
                                       int cols, float near_ratio, std::uint8_t* out) {
  for (int u = 1; u + 1 < cols; ++u) {
    const float d = row[u];
    int valid = 0, not_far = 0;
    count_neighbour(d, up[u - 1], near_ratio, valid, not_far);
    count_neighbour(d, up[u], near_ratio, valid, not_far);
    count_neighbour(d, up[u + 1], near_ratio, valid, not_far);
    count_neighbour(d, row[u - 1], near_ratio, valid, not_far);
    count_neighbour(d, row[u + 1], near_ratio, valid, not_far);
    count_neighbour(d, down[u - 1], near_ratio, valid, not_far);
    count_neighbour(d, down[u], near_ratio, valid, not_far);
    count_neighbour(d, down[u + 1], near_ratio, valid, not_far);
    out[u] = (valid_depth(d) & (valid >= 5) & (not_far <= 1)) ? 255 : 0;
  }
}

}  // namespace

cv::Mat find_dust_specks(const cv::Mat& depth_m, const DustFilterConfig& config) {
  cv::Mat mask(depth_m.size(), CV_8UC1, cv::Scalar(0));
  if (depth_m.rows < 3 || depth_m.cols < 3) return mask;
  const auto ratio = static_cast<float>(config.near_ratio);
  tbb::parallel_for(tbb::blocked_range<int>(1, depth_m.rows - 1, 32), [&](const auto& rows) {
    for (int v = rows.begin(); v < rows.end(); ++v) {
      find_specks_in_row(depth_m.ptr<float>(v - 1), depth_m.ptr<float>(v),
                         depth_m.ptr<float>(v + 1), depth_m.cols, ratio, mask.ptr<std::uint8_t>(v));
    }
  });
  return mask;
}

int remove_dust_specks(cv::Mat& gray, cv::Mat& depth_m, const DustFilterConfig& config) {
  if (!config.enabled || depth_m.empty() || depth_m.size() != gray.size()) return 0;
  const cv::Mat mask = find_dust_specks(depth_m, config);
  const cv::Mat original = gray.clone();
  int specks = 0;
  for (int v = 1; v + 1 < mask.rows; ++v) {
    const auto* m = mask.ptr<std::uint8_t>(v);
    for (int u = 1; u + 1 < mask.cols; ++u) {
      if (m[u] == 0) continue;
      std::array<std::uint8_t, 8> levels{};
      std::size_t n = 0;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          if ((du != 0 || dv != 0) && mask.at<std::uint8_t>(v + dv, u + du) == 0) {
            levels[n++] = original.at<std::uint8_t>(v + dv, u + du);
          }
        }
      }
      if (n > 0) {
        const auto middle = levels.begin() + static_cast<std::ptrdiff_t>(n / 2);
        std::nth_element(levels.begin(), middle, levels.begin() + static_cast<std::ptrdiff_t>(n));
        gray.at<std::uint8_t>(v, u) = *middle;
      }
      depth_m.at<float>(v, u) = 0.0f;
      ++specks;
    }
  }
  return specks;
}

}  // namespace minemap::slam
