#include "minemap/depth/filters.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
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

// One causal plus one anti-causal recursive pass along a line of n samples `stride` apart.
void smooth_line(float* line, int n, int stride, float alpha, float step) {
  for (int pass = 0; pass < 2; ++pass) {
    const int begin = pass == 0 ? 1 : n - 2, end = pass == 0 ? n : -1, dir = pass == 0 ? 1 : -1;
    for (int i = begin; i != end; i += dir) {
      float& z = line[i * stride];
      const float previous = line[(i - dir) * stride];
      if (z > 0.0f && previous > 0.0f && close(z, previous, step))
        z = alpha * previous + (1.0f - alpha) * z;
    }
  }
}

// Fills runs of invalid samples up to max_hole long: interpolated when the two ends agree,
// else (with far_fill) with the farther end.
void fill_line(float* line, int n, int stride, int max_hole, float step, bool far_fill) {
  int last_valid = -1;
  for (int i = 0; i < n; ++i) {
    const float z = line[i * stride];
    if (z <= 0.0f) continue;
    const int gap = i - last_valid - 1;
    if (last_valid >= 0 && gap > 0 && gap <= max_hole) {
      const float a = line[last_valid * stride];
      if (close(a, z, step)) {
        for (int k = 1; k <= gap; ++k)
          line[(last_valid + k) * stride] =
              a + (z - a) * static_cast<float>(k) / static_cast<float>(gap + 1);
      } else if (far_fill) {
        for (int k = 1; k <= gap; ++k) line[(last_valid + k) * stride] = std::max(a, z);
      }
    }
    last_valid = i;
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
      smooth_line(data + y * stride, cols, 1, config.alpha, config.max_relative_step);
    });
    tbb::parallel_for(0, cols, [&](int x) {
      smooth_line(data + x, rows, stride, config.alpha, config.max_relative_step);
    });
  }
  if (config.max_hole_px > 0) {
    tbb::parallel_for(0, rows, [&](int y) {
      fill_line(data + y * stride, cols, 1, config.max_hole_px, config.max_relative_step,
                config.fill_occlusions);
    });
    tbb::parallel_for(0, cols, [&](int x) {
      fill_line(data + x, rows, stride, config.max_hole_px, config.max_relative_step, false);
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
  cv::Mat out = depth_m.clone();
  cv::Mat label(depth_m.size(), CV_32SC1, cv::Scalar(0));
  std::vector<cv::Point> stack, region;
  int next_label = 0;
  for (int y = 0; y < out.rows; ++y) {
    for (int x = 0; x < out.cols; ++x) {
      if (out.at<float>(y, x) <= 0.0f || label.at<int>(y, x) != 0) continue;
      // Flood fill one region of smoothly connected depths.
      region.clear();
      stack.assign(1, {x, y});
      label.at<int>(y, x) = ++next_label;
      while (!stack.empty()) {
        const cv::Point p = stack.back();
        stack.pop_back();
        region.push_back(p);
        const float z = out.at<float>(p);
        for (const cv::Point d :
             {cv::Point(1, 0), cv::Point(-1, 0), cv::Point(0, 1), cv::Point(0, -1)}) {
          const cv::Point q = p + d;
          if (q.x < 0 || q.y < 0 || q.x >= out.cols || q.y >= out.rows || label.at<int>(q) != 0)
            continue;
          const float zq = out.at<float>(q);
          if (zq <= 0.0f || !close(z, zq, config.max_relative_step)) continue;
          label.at<int>(q) = next_label;
          stack.push_back(q);
        }
      }
      if (static_cast<int>(region.size()) < config.max_size_px) {
        for (const cv::Point& p : region) out.at<float>(p) = 0.0f;
      }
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
