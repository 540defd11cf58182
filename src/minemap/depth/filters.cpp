#include "minemap/depth/filters.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "minemap/core/error.hpp"
#include "minemap/core/simd_clones.hpp"

namespace minemap::depth {

namespace {

void require_depth(const cv::Mat& depth_m) {
  if (depth_m.empty() || depth_m.type() != CV_32FC1)
    throw InputError("depth filter: expected a CV_32FC1 depth map");
}

bool close(float a, float b, float max_relative_step) {
  return std::abs(a - b) <= max_relative_step * std::min(a, b);
}

// One causal plus one anti-causal recursive pass down every column of x0..x1, a row at a
// time: each column is a serial recursion, the columns side by side are vector lanes. The row
// passes run on the transposed map. Built for AVX2 and the baseline (no FMA either way, so
// the same sums).
MINEMAP_CLONES void smooth_columns(cv::Mat& depth, int x0, int x1, float alpha, float step) {
  for (int pass = 0; pass < 2; ++pass) {
    const int begin = pass == 0 ? 1 : depth.rows - 2, end = pass == 0 ? depth.rows : -1;
    const int dir = pass == 0 ? 1 : -1;
    for (int y = begin; y != end; y += dir) {
      float* __restrict z = depth.ptr<float>(y);
      const float* __restrict previous = depth.ptr<float>(y - dir);
      for (int x = x0; x < x1; ++x) {
        const float a = z[x], b = previous[x];
        const bool smooth = (a > 0.0f) & (b > 0.0f) & (std::abs(a - b) <= step * std::min(a, b));
        z[x] = smooth ? alpha * b + (1.0f - alpha) * a : a;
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
// held by the caller is left to the caller). The caller may hold it on another thread (the run's
// frame loader hands results to the tracking thread) and drop it at any time: OpenCV changes the
// count with acquire-release read-modify-writes (CV_XADD), so it is read here with an acquire
// load. Seeing 1 then means the other holder's last use of the pixels happened before ours.
void own(cv::Mat& buffer, cv::Size size, int type) {
  if (buffer.u != nullptr &&
      std::atomic_ref<int>(buffer.u->refcount).load(std::memory_order_acquire) > 1) {
    buffer.release();
  }
  buffer.create(size, type);
}

void check_median(const MedianConfig& config) {
  if (config.kernel != 3 && config.kernel != 5) {
    throw InputError("median filter: kernel " + std::to_string(config.kernel) + " must be 3 or 5");
  }
}

// A comparator network that sorts the first `wires` of 32 values ascending (Batcher's odd-even
// merge sort; the unused wires hold +infinity, so comparators that touch them do nothing and
// are dropped), pruned to the comparators that reach outputs 0..needed-1.
struct Comparator {
  std::uint8_t lo, hi;
};
struct SortNetwork {
  std::array<Comparator, 256> comparators{};
  int size = 0;
};

constexpr SortNetwork make_network(int wires, int needed) {
  SortNetwork all;
  constexpr int n = 32;
  for (int p = 1; p < n; p *= 2) {
    for (int k = p; k >= 1; k /= 2) {
      for (int j = k % p; j + k < n; j += 2 * k) {
        for (int i = 0; i < std::min(k, n - j - k); ++i) {
          const int a = i + j, b = i + j + k;
          if (a / (2 * p) == b / (2 * p) && b < wires) {
            all.comparators[static_cast<std::size_t>(all.size++)] = {static_cast<std::uint8_t>(a),
                                                                     static_cast<std::uint8_t>(b)};
          }
        }
      }
    }
  }
  std::array<bool, n> used{};
  for (int w = 0; w < needed; ++w) used[static_cast<std::size_t>(w)] = true;
  std::array<bool, 256> keep{};
  for (int c = all.size - 1; c >= 0; --c) {
    const Comparator cmp = all.comparators[static_cast<std::size_t>(c)];
    if (!used[cmp.lo] && !used[cmp.hi]) continue;
    keep[static_cast<std::size_t>(c)] = used[cmp.lo] = used[cmp.hi] = true;
  }
  SortNetwork pruned;
  for (int c = 0; c < all.size; ++c) {
    if (keep[static_cast<std::size_t>(c)])
      pruned.comparators[static_cast<std::size_t>(pruned.size++)] =
          all.comparators[static_cast<std::size_t>(c)];
  }
  return pruned;
}

// The valid-only median ranks at most (kernel^2)/2 from the bottom: only those outputs count.
constexpr SortNetwork kMedian3 = make_network(9, 9 / 2 + 1);
constexpr SortNetwork kMedian5 = make_network(25, 25 / 2 + 1);

// Eight floats in one vector register in the AVX2 copy of median_row, two SSE registers in the
// default one (GCC's and Clang's generic vectors).
using Lane = float __attribute__((vector_size(32)));
constexpr int kLaneWidth = 8, kLanes = 2;  // 16 neighbouring pixels at a time
using Wire = std::array<Lane, kLanes>;
using Counts = int __attribute__((vector_size(32)));  // a comparison's lanes: -1 true, 0 false

// No value is NaN (no reading is +infinity), so the selects are min and max.
MINEMAP_INLINE void compare_exchange(Wire& a, Wire& b) {
  for (int l = 0; l < kLanes; ++l) {
    const Lane x = a[static_cast<std::size_t>(l)], y = b[static_cast<std::size_t>(l)];
    a[static_cast<std::size_t>(l)] = x < y ? x : y;
    b[static_cast<std::size_t>(l)] = x < y ? y : x;
  }
}

// Row y of the valid-only median from the zero-padded map, in groups of 16 pixels, where
// `slow` marks a pixel next to a hole (elsewhere `out` holds the whole window's median already).
// Each window's values go through the network with the invalid ones as +infinity (sorted after
// the valid ones), so that the median is the middle one of the valid values, whatever their
// count.
// A group's window values, invalid ones as +infinity, and the count of valid ones per pixel:
// a full group of 16 as whole vectors, a shorter one at the row's end pixel by pixel.
MINEMAP_INLINE void load_window(const cv::Mat& padded, int y, int x0, int pixels, int kernel,
                                std::array<Wire, 25>& v, std::array<int, 16>& count) {
  constexpr float kNone = std::numeric_limits<float>::infinity();
  constexpr int kPixels = kLaneWidth * kLanes;
  if (pixels == kPixels) {
    std::array<Counts, kLanes> counts{};
    for (int dy = 0; dy < kernel; ++dy) {
      const float* row = padded.ptr<float>(y + dy) + x0;
      for (int dx = 0; dx < kernel; ++dx) {
        Wire& w = v[static_cast<std::size_t>(dy * kernel + dx)];
        for (int l = 0; l < kLanes; ++l) {
          Lane z;
          std::memcpy(&z, row + dx + l * kLaneWidth, sizeof z);
          const Counts valid = z > 0.0f;  // -1 where valid
          w[static_cast<std::size_t>(l)] = valid ? z : kNone - Lane{};
          counts[static_cast<std::size_t>(l)] -= valid;
        }
      }
    }
    for (int p = 0; p < kPixels; ++p) {
      count[static_cast<std::size_t>(p)] =
          counts[static_cast<std::size_t>(p / kLaneWidth)][p % kLaneWidth];
    }
    return;
  }
  alignas(32) std::array<float, kPixels> values;
  count.fill(0);
  for (int dy = 0; dy < kernel; ++dy) {
    const float* row = padded.ptr<float>(y + dy) + x0;
    for (int dx = 0; dx < kernel; ++dx) {
      values.fill(kNone);
      for (int p = 0; p < pixels; ++p) {
        const float z = row[p + dx];
        values[static_cast<std::size_t>(p)] = z > 0.0f ? z : kNone;
        count[static_cast<std::size_t>(p)] += z > 0.0f ? 1 : 0;
      }
      std::memcpy(v[static_cast<std::size_t>(dy * kernel + dx)].data(), values.data(),
                  sizeof(values));
    }
  }
}

MINEMAP_CLONES void median_row(const cv::Mat& padded, int y, int kernel, const SortNetwork& network,
                               const uchar* slow, const float* centre, float* out, int cols) {
  constexpr int kPixels = kLaneWidth * kLanes;
  std::array<Wire, 25> v;
  std::array<int, kPixels> count;
  for (int x0 = 0; x0 < cols; x0 += kPixels) {
    const int pixels = std::min(kPixels, cols - x0);
    if (std::none_of(slow + x0, slow + x0 + pixels, [](uchar s) { return s != 0; })) continue;
    load_window(padded, y, x0, pixels, kernel, v, count);
    for (int c = 0; c < network.size; ++c) {
      const Comparator cmp = network.comparators[static_cast<std::size_t>(c)];
      compare_exchange(v[cmp.lo], v[cmp.hi]);
    }
    for (int p = 0; p < pixels; ++p) {
      const Wire& middle = v[static_cast<std::size_t>(count[static_cast<std::size_t>(p)] / 2)];
      const float median = middle[static_cast<std::size_t>(p / kLaneWidth)][p % kLaneWidth];
      out[x0 + p] = centre[x0 + p] > 0.0f ? median : 0.0f;
    }
  }
}

// The median of depth_m into out (not in place): at every pixel with a reading, the median of
// the valid readings in its window (the upper middle one of an even count); 0 where it has none.
void median_into(const cv::Mat& depth_m, cv::Mat& out, FilterWorkspace& ws,
                 const MedianConfig& config) {
  const int half = config.kernel / 2;
  // OpenCV's vectorised median where the whole window is valid (OpenCV's would count the
  // zeros next to holes); the network's valid-only median in the groups of pixels that hold
  // one next to a hole.
  cv::medianBlur(depth_m, out, config.kernel);
  cv::compare(depth_m, 0.0, ws.mask, cv::CMP_GT);  // a reading; not NaN, 0 or negative
  cv::bitwise_not(ws.mask, ws.mask);
  cv::dilate(ws.mask, ws.near_hole, cv::Mat(), cv::Point(-1, -1), half, cv::BORDER_CONSTANT,
             cv::Scalar(255));
  // Zeros (no reading) around the image, so that every window is whole: the valid values of
  // a clipped window and of the padded one are the same.
  cv::copyMakeBorder(depth_m, ws.padded_depth, half, half, half, half, cv::BORDER_CONSTANT,
                     cv::Scalar(0.0));
  const SortNetwork& network = config.kernel == 3 ? kMedian3 : kMedian5;
  tbb::parallel_for(
      tbb::blocked_range<int>(0, depth_m.rows, 8), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y < r.end(); ++y) {
          median_row(ws.padded_depth, y, config.kernel, network, ws.near_hole.ptr<uchar>(y),
                     depth_m.ptr<float>(y), out.ptr<float>(y), depth_m.cols);
        }
      });
}

void check_spatial(const SpatialConfig& config) {
  if (config.alpha < 0.0f || config.alpha >= 1.0f)
    throw InputError("spatial filter: alpha must be in [0, 1)");
}

void spatial_in_place(cv::Mat& out, FilterWorkspace& ws, const SpatialConfig& config) {
  auto* data = out.ptr<float>(0);
  const int rows = out.rows, cols = out.cols;
  const int stride = static_cast<int>(out.step1());
  const auto smooth_all_columns = [&](cv::Mat& map) {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, map.cols, 64), [&](const tbb::blocked_range<int>& r) {
          smooth_columns(map, r.begin(), r.end(), config.alpha, config.max_relative_step);
        });
  };
  for (int iteration = 0; iteration < config.iterations; ++iteration) {
    cv::transpose(out, ws.transposed);  // the rows' passes
    smooth_all_columns(ws.transposed);
    cv::transpose(ws.transposed, out);
    smooth_all_columns(out);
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

// The root of pixel i's region, halving the path on the way (labels point to lower indices).
int region_root(std::vector<int>& label, int i) {
  while (label[static_cast<std::size_t>(i)] != i) {
    const int up = label[static_cast<std::size_t>(label[static_cast<std::size_t>(i)])];
    label[static_cast<std::size_t>(i)] = up;
    i = up;
  }
  return i;
}

// The regions of smoothly connected depths (4-neighbours within the relative step) as
// union-find labels in one raster pass, their sizes in a second, and the small ones cleared
// in a third: the same regions a flood fill finds, read in memory order.
void speckles_in_place(cv::Mat& depth, FilterWorkspace& ws, const SpeckleConfig& config) {
  const int rows = depth.rows, cols = depth.cols;
  std::vector<int>& label = ws.region_label;  // -1: no reading
  std::vector<int>& size = ws.region_size;    // per root
  label.assign(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols), -1);
  const float step = config.max_relative_step;
  for (int y = 0; y < rows; ++y) {
    const float* z = depth.ptr<float>(y);
    const float* above = y > 0 ? depth.ptr<float>(y - 1) : nullptr;
    int root = -1;  // of the pixel to the left, after its joins; -1: not joined to it
    for (int x = 0; x < cols; ++x) {
      if (z[x] <= 0.0f) {  // a NaN gets a region of its own, as +-inf do
        root = -1;
        continue;
      }
      const int i = y * cols + x;
      if (!(root >= 0 && z[x - 1] > 0.0f && close(z[x], z[x - 1], step))) root = i;
      label[static_cast<std::size_t>(i)] = root;
      if (above != nullptr && above[x] > 0.0f && close(z[x], above[x], step)) {
        const int up = region_root(label, i - cols);
        if (up != root) {  // the lower root stays
          label[static_cast<std::size_t>(std::max(up, root))] = std::min(up, root);
          root = std::min(up, root);
        }
      }
    }
  }
  // Every label points to a lower (or its own) index, so in index order a label's own label
  // is already its root: one step makes each label the root.
  size.assign(label.size(), 0);
  for (int& l : label) {
    if (l < 0) continue;
    l = label[static_cast<std::size_t>(l)];
    ++size[static_cast<std::size_t>(l)];
  }
  for (int y = 0; y < rows; ++y) {
    float* z = depth.ptr<float>(y);
    const int* l = &label[static_cast<std::size_t>(y) * static_cast<std::size_t>(cols)];
    for (int x = 0; x < cols; ++x) {
      if (l[x] >= 0 && size[static_cast<std::size_t>(l[x])] < config.max_size_px) z[x] = 0.0f;
    }
  }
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
  FilterWorkspace ws;
  spatial_in_place(out, ws, config);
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
    if (const auto* s = std::get_if<SpatialConfig>(&stage)) spatial_in_place(ws_.work, ws_, *s);
    if (const auto* r = std::get_if<RangeConfig>(&stage)) range_in_place(ws_.work, *r);
    if (const auto* p = std::get_if<SpeckleConfig>(&stage)) speckles_in_place(ws_.work, ws_, *p);
  }
  return ws_.work;
}

std::vector<FilterStage> default_chain() {
  return {RangeConfig{}, MedianConfig{}, SpeckleConfig{}, TemporalConfig{}, SpatialConfig{}};
}

}  // namespace minemap::depth
