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

// One causal plus one anti-causal recursive pass along each of a block of up to kRowBlock rows
// of n samples. Each row is a serial recursion; interleaving the rows lets their chains overlap.
constexpr int kRowBlock = 8;

void smooth_rows(float* const* rows, int count, int n, float alpha, float step) {
  for (int pass = 0; pass < 2; ++pass) {
    const int begin = pass == 0 ? 1 : n - 2, end = pass == 0 ? n : -1, dir = pass == 0 ? 1 : -1;
    for (int i = begin; i != end; i += dir) {
      for (int r = 0; r < count; ++r) {
        float* line = rows[r];
        const float z = line[i], previous = line[i - dir];
        const bool smooth =
            z > 0.0f && previous > 0.0f && std::abs(z - previous) <= step * std::min(z, previous);
        line[i] = smooth ? alpha * previous + (1.0f - alpha) * z : z;
      }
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

// A buffer of this size and type that no one else holds (a result handed out earlier and still
// held by the caller is left to the caller).
void own(cv::Mat& buffer, cv::Size size, int type) {
  if (buffer.u != nullptr && buffer.u->refcount > 1) buffer.release();
  buffer.create(size, type);
}

void check_median(const MedianConfig& config) {
  if (config.kernel != 3 && config.kernel != 5) {
    throw InputError("median filter: kernel " + std::to_string(config.kernel) + " must be 3 or 5");
  }
}

// The median of depth_m into out (not in place).
void median_into(const cv::Mat& depth_m, cv::Mat& out, FilterWorkspace& ws,
                 const MedianConfig& config) {
  const int half = config.kernel / 2;
  // OpenCV's vectorised median where the whole window is valid; the valid-only median by hand
  // at the pixels next to holes (OpenCV's would count the zeros).
  cv::medianBlur(depth_m, out, config.kernel);
  cv::compare(depth_m, 0.0, ws.mask, cv::CMP_LE);
  cv::dilate(ws.mask, ws.near_hole, cv::Mat(), cv::Point(-1, -1), half, cv::BORDER_CONSTANT,
             cv::Scalar(255));
  // Zeros (no reading) around the image, so that every window is whole: the valid values of
  // a clipped window and of the padded one are the same.
  cv::copyMakeBorder(depth_m, ws.padded_depth, half, half, half, half, cv::BORDER_CONSTANT,
                     cv::Scalar(0.0));
  const int kernel = config.kernel;
  tbb::parallel_for(0, depth_m.rows, [&](int y) {
    std::array<float, 25> window{};
    float* o = out.ptr<float>(y);
    const uchar* slow = ws.near_hole.ptr<uchar>(y);
    const float* centre = depth_m.ptr<float>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      if (!slow[x]) continue;
      if (centre[x] <= 0.0f) {
        o[x] = 0.0f;
        continue;
      }
      std::size_t count = 0;  // the window's valid values, gathered without branches
      for (int dy = 0; dy < kernel; ++dy) {
        const float* row = ws.padded_depth.ptr<float>(y + dy) + x;
        for (int dx = 0; dx < kernel; ++dx) {
          window[count] = row[dx];
          count += row[dx] > 0.0f ? 1 : 0;
        }
      }
      const auto middle = window.begin() + static_cast<std::ptrdiff_t>(count / 2);
      std::nth_element(window.begin(), middle, window.begin() + static_cast<std::ptrdiff_t>(count));
      o[x] = *middle;
    }
  });
}

void check_spatial(const SpatialConfig& config) {
  if (config.alpha < 0.0f || config.alpha >= 1.0f)
    throw InputError("spatial filter: alpha must be in [0, 1)");
}

void spatial_in_place(cv::Mat& out, const SpatialConfig& config) {
  auto* data = out.ptr<float>(0);
  const int rows = out.rows, cols = out.cols;
  const int stride = static_cast<int>(out.step1());
  const int blocks = (rows + kRowBlock - 1) / kRowBlock;
  for (int iteration = 0; iteration < config.iterations; ++iteration) {
    tbb::parallel_for(0, blocks, [&](int block) {
      std::array<float*, kRowBlock> lines{};
      const int first = block * kRowBlock, count = std::min(kRowBlock, rows - first);
      for (int r = 0; r < count; ++r)
        lines[static_cast<std::size_t>(r)] = out.ptr<float>(first + r);
      smooth_rows(lines.data(), count, cols, config.alpha, config.max_relative_step);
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
}

void check_range(const RangeConfig& config) {
  if (!(config.min_m >= 0.0f && config.max_m > config.min_m)) {
    throw InputError("range filter: need 0 <= min < max, got " + std::to_string(config.min_m) +
                     " and " + std::to_string(config.max_m));
  }
}

void range_in_place(cv::Mat& depth, const RangeConfig& config) {
  tbb::parallel_for(0, depth.rows, [&](int y) {
    float* z = depth.ptr<float>(y);
    for (int x = 0; x < depth.cols; ++x)
      z[x] = z[x] < config.min_m || z[x] > config.max_m ? 0.0f : z[x];
  });
}

// Flood fill on a copy with a one-pixel invalid border, so that no neighbour needs a bounds
// check; small regions are zeroed there and the interior copied back.
void speckles_in_place(cv::Mat& depth, FilterWorkspace& ws, const SpeckleConfig& config) {
  const int cols = depth.cols + 2;
  cv::copyMakeBorder(depth, ws.padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  float* z = ws.padded.ptr<float>(0);
  const int size = static_cast<int>(ws.padded.total());
  ws.seen.assign(static_cast<std::size_t>(size), 0);
  std::vector<int>& stack = ws.stack;
  std::vector<int>& region = ws.region;
  const float step = config.max_relative_step;
  const auto visit = [&](float from, int to) {
    if (ws.seen[static_cast<std::size_t>(to)] || z[to] <= 0.0f || !close(from, z[to], step)) return;
    ws.seen[static_cast<std::size_t>(to)] = 1;
    stack.push_back(to);
  };
  for (int start = cols; start < size - cols; ++start) {
    if (z[start] <= 0.0f || ws.seen[static_cast<std::size_t>(start)]) continue;
    // Flood fill one region of smoothly connected depths.
    region.clear();
    stack.assign(1, start);
    ws.seen[static_cast<std::size_t>(start)] = 1;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      region.push_back(i);
      const float here = z[i];
      visit(here, i - 1);
      visit(here, i + 1);
      visit(here, i - cols);
      visit(here, i + cols);
    }
    if (static_cast<int>(region.size()) < config.max_size_px) {
      for (const int i : region) z[i] = 0.0f;
    }
  }
  ws.padded(cv::Rect(1, 1, depth.cols, depth.rows)).copyTo(depth);
}

}  // namespace

cv::Mat median_filter(const cv::Mat& depth_m, const MedianConfig& config) {
  require_depth(depth_m);
  check_median(config);
  FilterWorkspace ws;
  cv::Mat out;
  median_into(depth_m, out, ws, config);
  return out;
}

cv::Mat spatial_filter(const cv::Mat& depth_m, const SpatialConfig& config) {
  require_depth(depth_m);
  check_spatial(config);
  cv::Mat out = depth_m.clone();
  spatial_in_place(out, config);
  return out;
}

cv::Mat range_filter(const cv::Mat& depth_m, const RangeConfig& config) {
  require_depth(depth_m);
  check_range(config);
  cv::Mat out = depth_m.clone();
  range_in_place(out, config);
  return out;
}

cv::Mat remove_speckles(const cv::Mat& depth_m, const SpeckleConfig& config) {
  require_depth(depth_m);
  FilterWorkspace ws;
  cv::Mat out = depth_m.clone();
  speckles_in_place(out, ws, config);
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
  cv::Mat out = depth_m.clone();
  apply_in_place(out);
  return out;
}

void TemporalFilter::apply_in_place(cv::Mat& depth_m) {
  require_depth(depth_m);
  if (smoothed_m_.size() != depth_m.size()) {
    smoothed_m_ = depth_m.clone();
    missing_frames_ = cv::Mat(depth_m.size(), CV_32SC1, cv::Scalar(0));
    return;
  }
  tbb::parallel_for(0, depth_m.rows, [&](int y) {
    float* z = depth_m.ptr<float>(y);  // read, then overwritten with the output
    float* s = smoothed_m_.ptr<float>(y);
    int* missing = missing_frames_.ptr<int>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      if (z[x] > 0.0f) {
        const bool agree = s[x] > 0.0f && close(z[x], s[x], config_.max_relative_step);
        s[x] = agree ? config_.alpha * z[x] + (1.0f - config_.alpha) * s[x] : z[x];
        missing[x] = 0;
        z[x] = s[x];
      } else if (s[x] > 0.0f && ++missing[x] <= config_.persistence_frames) {
        z[x] = s[x];
      } else {
        s[x] = 0.0f;
        z[x] = 0.0f;
      }
    }
  });
}

std::string stage_name(const FilterStage& stage) {
  static constexpr std::array<const char*, 5> names = {"median", "temporal", "spatial", "range",
                                                       "speckle"};
  return names[stage.index()];
}

DepthFilterChain::DepthFilterChain(std::vector<FilterStage> stages) : stages_(std::move(stages)) {
  for (const FilterStage& stage : stages_) {
    if (const auto* t = std::get_if<TemporalConfig>(&stage)) temporal_.emplace_back(*t);
    if (const auto* m = std::get_if<MedianConfig>(&stage)) check_median(*m);
    if (const auto* s = std::get_if<SpatialConfig>(&stage)) check_spatial(*s);
    if (const auto* r = std::get_if<RangeConfig>(&stage)) check_range(*r);
  }
}

cv::Mat DepthFilterChain::apply(const cv::Mat& depth_m) {
  require_depth(depth_m);
  // Every stage works in place on the chain's own buffer (the median through a second one):
  // no allocation per frame unless the caller still holds the previous result.
  own(ws_.work, depth_m.size(), CV_32FC1);
  depth_m.copyTo(ws_.work);
  std::size_t temporal_index = 0;
  for (const FilterStage& stage : stages_) {
    if (const auto* m = std::get_if<MedianConfig>(&stage)) {
      own(ws_.scratch, depth_m.size(), CV_32FC1);
      median_into(ws_.work, ws_.scratch, ws_, *m);
      std::swap(ws_.work, ws_.scratch);
    }
    if (std::holds_alternative<TemporalConfig>(stage))
      temporal_[temporal_index++].apply_in_place(ws_.work);
    if (const auto* s = std::get_if<SpatialConfig>(&stage)) spatial_in_place(ws_.work, *s);
    if (const auto* r = std::get_if<RangeConfig>(&stage)) range_in_place(ws_.work, *r);
    if (const auto* p = std::get_if<SpeckleConfig>(&stage)) speckles_in_place(ws_.work, ws_, *p);
  }
  return ws_.work;
}

std::vector<FilterStage> default_chain() {
  return {RangeConfig{}, MedianConfig{}, SpeckleConfig{}, TemporalConfig{}, SpatialConfig{}};
}

}  // namespace minemap::depth
