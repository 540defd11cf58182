#include "minemap/depth/filters.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>

#include "minemap/core/error.hpp"

namespace minemap::depth {

namespace {

void require_depth(const cv::Mat& depth_m) {
  if (depth_m.empty() || depth_m.type() != CV_32FC1)
    throw InputError("depth filter: expected a CV_32FC1 depth map");
}

bool close(float a, float b, float max_relative_step) {
  return std::abs(a - b) <= max_relative_step * std::min(a, b);
}

// One causal plus one anti-causal recursive pass along a row of n samples.
void smooth_line(float* line, int n, float alpha, float step) {
  for (int pass = 0; pass < 2; ++pass) {
    const int begin = pass == 0 ? 1 : n - 2, end = pass == 0 ? n : -1, dir = pass == 0 ? 1 : -1;
    for (int i = begin; i != end; i += dir) {
      float& z = line[i];
      const float previous = line[i - dir];
      if (z > 0.0f && previous > 0.0f && close(z, previous, step))
        z = alpha * previous + (1.0f - alpha) * z;
    }
  }
}

// The same two passes down every column of x0..x1, a row at a time (contiguous, vectorised).
void smooth_columns(cv::Mat& depth, int x0, int x1, float alpha, float step) {
  for (int pass = 0; pass < 2; ++pass) {
    const int begin = pass == 0 ? 1 : depth.rows - 2, end = pass == 0 ? depth.rows : -1;
    const int dir = pass == 0 ? 1 : -1;
    for (int y = begin; y != end; y += dir) {
      float* z = depth.ptr<float>(y);
      const float* previous = depth.ptr<float>(y - dir);
      for (int x = x0; x < x1; ++x) {
        const bool smooth = z[x] > 0.0f && previous[x] > 0.0f &&
                            std::abs(z[x] - previous[x]) <= step * std::min(z[x], previous[x]);
        z[x] = smooth ? alpha * previous[x] + (1.0f - alpha) * z[x] : z[x];
      }
    }
  }
}

// Fills runs of invalid samples up to max_hole long: interpolated when the two ends agree,
// else (with far_fill) with the farther end.
void fill_line(float* line, int n, int max_hole, float step, bool far_fill) {
  int last_valid = -1;
  for (int i = 0; i < n; ++i) {
    const float z = line[i];
    if (z <= 0.0f) continue;
    const int gap = i - last_valid - 1;
    if (last_valid >= 0 && gap > 0 && gap <= max_hole) {
      const float a = line[last_valid];
      if (close(a, z, step)) {
        for (int k = 1; k <= gap; ++k)
          line[last_valid + k] = a + (z - a) * static_cast<float>(k) / static_cast<float>(gap + 1);
      } else if (far_fill) {
        for (int k = 1; k <= gap; ++k) line[last_valid + k] = std::max(a, z);
      }
    }
    last_valid = i;
  }
}

// fill_line (interpolation only) down every column of x0..x1, a row at a time.
void fill_columns(cv::Mat& depth, int x0, int x1, int max_hole, float step) {
  std::vector<int> last_valid(static_cast<std::size_t>(x1 - x0), -1);
  for (int y = 0; y < depth.rows; ++y) {
    const float* row = depth.ptr<float>(y);
    for (int x = x0; x < x1; ++x) {
      const float z = row[x];
      if (z <= 0.0f) continue;
      int& last = last_valid[static_cast<std::size_t>(x - x0)];
      const int gap = y - last - 1;
      if (last >= 0 && gap > 0 && gap <= max_hole) {
        const float a = depth.at<float>(last, x);
        if (close(a, z, step)) {
          for (int k = 1; k <= gap; ++k)
            depth.at<float>(last + k, x) =
                a + (z - a) * static_cast<float>(k) / static_cast<float>(gap + 1);
        }
      }
      last = y;
    }
  }
}

}  // namespace

cv::Mat median_filter(const cv::Mat& depth_m, const MedianConfig& config) {
  require_depth(depth_m);
  if (config.kernel != 3 && config.kernel != 5) {
    throw InputError("median filter: kernel " + std::to_string(config.kernel) + " must be 3 or 5");
  }
  const int half = config.kernel / 2;
  // OpenCV's vectorised median where the whole window is valid; the valid-only median by hand
  // at the pixels next to holes (OpenCV's would count the zeros).
  cv::Mat out;
  cv::medianBlur(depth_m, out, config.kernel);
  cv::Mat invalid = depth_m <= 0.0f, near_hole;
  cv::dilate(invalid, near_hole, cv::Mat(), cv::Point(-1, -1), half, cv::BORDER_CONSTANT,
             cv::Scalar(255));
  tbb::parallel_for(0, depth_m.rows, [&](int y) {
    std::array<float, 25> window{};
    float* o = out.ptr<float>(y);
    const uchar* slow = near_hole.ptr<uchar>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      if (!slow[x]) continue;
      if (depth_m.at<float>(y, x) <= 0.0f) {
        o[x] = 0.0f;
        continue;
      }
      int count = 0;
      for (int yy = std::max(0, y - half); yy <= std::min(depth_m.rows - 1, y + half); ++yy) {
        const float* row = depth_m.ptr<float>(yy);
        for (int xx = std::max(0, x - half); xx <= std::min(depth_m.cols - 1, x + half); ++xx) {
          if (row[xx] > 0.0f) window[static_cast<std::size_t>(count++)] = row[xx];
        }
      }
      std::nth_element(window.begin(), window.begin() + count / 2, window.begin() + count);
      o[x] = window[static_cast<std::size_t>(count / 2)];
    }
  });
  return out;
}

cv::Mat spatial_filter(const cv::Mat& depth_m, const SpatialConfig& config) {
  require_depth(depth_m);
  if (config.alpha < 0.0f || config.alpha >= 1.0f)
    throw InputError("spatial filter: alpha must be in [0, 1)");
  cv::Mat out = depth_m.clone();
  auto* data = out.ptr<float>(0);
  const int rows = out.rows, cols = out.cols;
  const int stride = static_cast<int>(out.step1());
  for (int iteration = 0; iteration < config.iterations; ++iteration) {
    tbb::parallel_for(0, rows, [&](int y) {
      smooth_line(data + y * stride, cols, config.alpha, config.max_relative_step);
    });
    tbb::parallel_for(tbb::blocked_range<int>(0, cols, 64), [&](const tbb::blocked_range<int>& r) {
      smooth_columns(out, r.begin(), r.end(), config.alpha, config.max_relative_step);
    });
  }
  if (config.max_hole_px > 0) {
    tbb::parallel_for(0, rows, [&](int y) {
      fill_line(data + y * stride, cols, config.max_hole_px, config.max_relative_step,
                config.fill_occlusions);
    });
    tbb::parallel_for(tbb::blocked_range<int>(0, cols, 64), [&](const tbb::blocked_range<int>& r) {
      fill_columns(out, r.begin(), r.end(), config.max_hole_px, config.max_relative_step);
    });
  }
  return out;
}

cv::Mat range_filter(const cv::Mat& depth_m, const RangeConfig& config) {
  require_depth(depth_m);
  if (!(config.min_m >= 0.0f && config.max_m > config.min_m)) {
    throw InputError("range filter: need 0 <= min < max, got " + std::to_string(config.min_m) +
                     " and " + std::to_string(config.max_m));
  }
  cv::Mat out = depth_m.clone();
  out.forEach<float>([&](float& z, const int*) {
    if (z < config.min_m || z > config.max_m) z = 0.0f;
  });
  return out;
}

cv::Mat remove_speckles(const cv::Mat& depth_m, const SpeckleConfig& config) {
  require_depth(depth_m);
  cv::Mat out = depth_m.clone();  // continuous
  const int rows = out.rows, cols = out.cols;
  float* z = out.ptr<float>(0);
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols),
                                 0);
  std::vector<int> stack, region;
  const auto visit = [&](int from, int to) {
    if (seen[static_cast<std::size_t>(to)] || z[to] <= 0.0f ||
        !close(z[from], z[to], config.max_relative_step))
      return;
    seen[static_cast<std::size_t>(to)] = 1;
    stack.push_back(to);
  };
  for (int start = 0; start < rows * cols; ++start) {
    if (z[start] <= 0.0f || seen[static_cast<std::size_t>(start)]) continue;
    // Flood fill one region of smoothly connected depths.
    region.clear();
    stack.assign(1, start);
    seen[static_cast<std::size_t>(start)] = 1;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      region.push_back(i);
      const int y = i / cols, x = i - y * cols;
      if (x > 0) visit(i, i - 1);
      if (x + 1 < cols) visit(i, i + 1);
      if (y > 0) visit(i, i - cols);
      if (y + 1 < rows) visit(i, i + cols);
    }
    if (static_cast<int>(region.size()) < config.max_size_px) {
      for (const int i : region) z[i] = 0.0f;
    }
  }
  return out;
}

TemporalFilter::TemporalFilter(TemporalConfig config) : config_(config) {
  if (!(config_.alpha > 0.0f && config_.alpha <= 1.0f))
    throw InputError("temporal filter: alpha must be in (0, 1]");
  if (config_.persistence_frames < 0)
    throw InputError("temporal filter: persistence must be >= 0 frames");
}

void TemporalFilter::reset() {
  smoothed_m_.release();
  missing_frames_.release();
}

cv::Mat TemporalFilter::apply(const cv::Mat& depth_m) {
  require_depth(depth_m);
  if (smoothed_m_.size() != depth_m.size()) {
    smoothed_m_ = depth_m.clone();
    missing_frames_ = cv::Mat(depth_m.size(), CV_32SC1, cv::Scalar(0));
    return depth_m.clone();
  }
  cv::Mat out(depth_m.size(), CV_32FC1);
  tbb::parallel_for(0, depth_m.rows, [&](int y) {
    const float* z = depth_m.ptr<float>(y);
    float* s = smoothed_m_.ptr<float>(y);
    int* missing = missing_frames_.ptr<int>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      if (z[x] > 0.0f) {
        const bool agree = s[x] > 0.0f && close(z[x], s[x], config_.max_relative_step);
        s[x] = agree ? config_.alpha * z[x] + (1.0f - config_.alpha) * s[x] : z[x];
        missing[x] = 0;
        o[x] = s[x];
      } else if (s[x] > 0.0f && ++missing[x] <= config_.persistence_frames) {
        o[x] = s[x];
      } else {
        s[x] = 0.0f;
        o[x] = 0.0f;
      }
    }
  });
  return out;
}

std::string stage_name(const FilterStage& stage) {
  static constexpr std::array<const char*, 5> names = {"median", "temporal", "spatial", "range",
                                                       "speckle"};
  return names[stage.index()];
}

DepthFilterChain::DepthFilterChain(std::vector<FilterStage> stages) : stages_(std::move(stages)) {
  for (const FilterStage& stage : stages_) {
    if (const auto* t = std::get_if<TemporalConfig>(&stage)) temporal_.emplace_back(*t);
  }
}

cv::Mat DepthFilterChain::apply(const cv::Mat& depth_m) {
  cv::Mat depth = depth_m;
  std::size_t temporal_index = 0;
  for (const FilterStage& stage : stages_) {
    if (const auto* m = std::get_if<MedianConfig>(&stage)) depth = median_filter(depth, *m);
    if (std::holds_alternative<TemporalConfig>(stage))
      depth = temporal_[temporal_index++].apply(depth);
    if (const auto* s = std::get_if<SpatialConfig>(&stage)) depth = spatial_filter(depth, *s);
    if (const auto* r = std::get_if<RangeConfig>(&stage)) depth = range_filter(depth, *r);
    if (const auto* p = std::get_if<SpeckleConfig>(&stage)) depth = remove_speckles(depth, *p);
  }
  return depth;
}

std::vector<FilterStage> default_chain() {
  return {RangeConfig{}, MedianConfig{}, SpeckleConfig{}, TemporalConfig{}, SpatialConfig{}};
}

}  // namespace minemap::depth
