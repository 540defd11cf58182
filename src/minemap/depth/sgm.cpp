#include "minemap/depth/sgm.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstring>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/core/simd_clones.hpp"

namespace minemap::depth {

namespace {

// 16 lanes of int16: one AVX2 register (two SSE2 ones in the default build).
using V16 = short __attribute__((vector_size(32)));
constexpr int kLanes = 16;
constexpr int kPad = 16;  // path buffers: kPad sentinel lanes before and after each pixel's run
constexpr short kSentinel = 0x7000;

MINEMAP_INLINE V16 load(const short* p) {
  V16 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
MINEMAP_INLINE void store(short* p, V16 v) { std::memcpy(p, &v, sizeof v); }
MINEMAP_INLINE V16 vmin(V16 a, V16 b) { return a < b ? a : b; }
MINEMAP_INLINE V16 vmax(V16 a, V16 b) { return a > b ? a : b; }
MINEMAP_INLINE V16 splat(int value) {  // a broadcast (shuffling lane 0 into every lane)
  return __builtin_shuffle(V16{static_cast<short>(value)}, V16{});
}
constexpr V16 kIota = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
// The minimum of the 16 lanes, by halving.
MINEMAP_INLINE short hmin(V16 v) {
  v = vmin(v, __builtin_shuffle(v, V16{8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7}));
  v = vmin(v, __builtin_shuffle(v, V16{4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11}));
  v = vmin(v, __builtin_shuffle(v, V16{2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13}));
  v = vmin(v, __builtin_shuffle(v, V16{1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14}));
  return v[0];
}
MINEMAP_INLINE bool any(V16 v) {
  using V4 = long long __attribute__((vector_size(32)));
  const V4 w = reinterpret_cast<V4>(v);
  return (w[0] | w[1] | w[2] | w[3]) != 0;
}

// Geometry of one frame and stripe.
struct Frame {
  int width, height, disparities, block, cap;
  int x0;      // first column with the full search range (= disparities)
  int valid;   // columns x0 .. width - 1
  int stride;  // shorts per pixel in a path buffer: disparities + 2 kPad
};

// Sobel x capped to [-cap, cap] and shifted to [0, 2 cap] (OpenCV SGBM's pre-filter); rows
// mirrored at the top and bottom, a zero derivative in the first and last column.
void prefilter(const cv::Mat& image, int cap, std::vector<unsigned char>& out) {
  const int w = image.cols, h = image.rows;
  out.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
  for (int y = 0; y < h; ++y) {
    const uchar* p = image.ptr<uchar>(y > 0 ? y - 1 : std::min(1, h - 1));
    const uchar* c = image.ptr<uchar>(y);
    const uchar* n = image.ptr<uchar>(y < h - 1 ? y + 1 : std::max(h - 2, 0));
    unsigned char* o = out.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    o[0] = o[w - 1] = static_cast<unsigned char>(cap);
    for (int x = 1; x < w - 1; ++x) {
      const int v = (c[x + 1] - c[x - 1]) * 2 + (p[x + 1] - p[x - 1]) + (n[x + 1] - n[x - 1]);
      o[x] = static_cast<unsigned char>(std::clamp(v, -cap, cap) + cap);
    }
  }
}

// Birchfield-Tomasi intervals of one row: value, and min / max with the half-way values to the
// neighbours, for the right row reversed and padded (index w - 1 - x + d_max for column x, so
// that the disparities of one left pixel are consecutive; columns left of 0 replicate column 0).
struct Interval {
  std::vector<short> v, lo, hi;
};

// 16 bytes from any address, widened to int16 lanes. The kernels below use always-inline
// functions, never lambdas: a lambda is not cloned with sweep_stripe (target_clones), so at -O0
// (make asan) the AVX2 clone called a default-target lambda with the other ABI for 32-byte
// vectors, and UBSan / ASan saw garbage pointers ("misaligned address", SEGV in load).
MINEMAP_INLINE V16 widen16(const unsigned char* p) {
  using U16 = unsigned char __attribute__((vector_size(16)));
  U16 bytes;
  std::memcpy(&bytes, p, sizeof bytes);
  return __builtin_convertvector(bytes, V16);
}

// Column x of a row of width w, one at a time (the ends and what the vector loop leaves).
MINEMAP_INLINE void interval_at(const unsigned char* row, int w, int x, Interval& out) {
  const int v = row[x];
  const int left = x > 0 ? (v + row[x - 1]) / 2 : v, right = x < w - 1 ? (v + row[x + 1]) / 2 : v;
  out.v[static_cast<std::size_t>(x)] = static_cast<short>(v);
  out.lo[static_cast<std::size_t>(x)] = static_cast<short>(std::min({v, left, right}));
  out.hi[static_cast<std::size_t>(x)] = static_cast<short>(std::max({v, left, right}));
}

MINEMAP_INLINE void intervals(const unsigned char* row, int w, int pad, bool reversed,
                              Interval& out) {
  const auto n = static_cast<std::size_t>(w + pad + kLanes);
  out.v.resize(n);
  out.lo.resize(n);
  out.hi.resize(n);
  // By column first (16 interior columns at a time), then reversed in place where asked.
  int x = 1;
  interval_at(row, w, 0, out);
  for (; x + kLanes + 1 <= w; x += kLanes) {
    const V16 v = widen16(row + x), left = (v + widen16(row + x - 1)) >> 1,
              right = (v + widen16(row + x + 1)) >> 1;
    store(&out.v[static_cast<std::size_t>(x)], v);
    store(&out.lo[static_cast<std::size_t>(x)], vmin(v, vmin(left, right)));
    store(&out.hi[static_cast<std::size_t>(x)], vmax(v, vmax(left, right)));
  }
  for (; x < w; ++x) interval_at(row, w, x, out);
  for (std::size_t i = static_cast<std::size_t>(w); i < n; ++i) {  // beyond the last column
    out.v[i] = out.v[i - 1];
    out.lo[i] = out.lo[i - 1];
    out.hi[i] = out.hi[i - 1];
  }
  if (!reversed) return;
  // Index w - 1 - x + pad for column x; indices past w - 1 + pad replicate column 0.
  for (std::vector<short>* a : {&out.v, &out.lo, &out.hi}) {
    std::vector<short>& values = *a;
    std::reverse(values.begin(), values.begin() + w);
    std::copy_backward(values.begin(), values.begin() + w, values.begin() + w + pad);
    std::fill(values.begin(), values.begin() + pad, values[static_cast<std::size_t>(pad)]);
    std::fill(values.begin() + w + pad, values.end(),
              values[static_cast<std::size_t>(w + pad - 1)]);
  }
}

struct RowIntervals {
  Interval left_filtered, left_raw, right_filtered, right_raw;
};

// Pixel costs of row y for columns first .. width - 1, all disparities: BT on the filtered
// image plus a quarter of BT on the intensities.
// Birchfield-Tomasi dissimilarity of 16 disparities: u (u0, u1 its interval) against v.
MINEMAP_INLINE V16 bt(V16 u, V16 u0, V16 u1, const short* v, const short* v0, const short* v1) {
  const V16 vv = load(v), vl = load(v0), vh = load(v1);
  const V16 c0 = vmax(vmax(u - vh, vl - u), V16{});
  const V16 c1 = vmax(vmax(vv - u1, u0 - vv), V16{});
  return vmin(c0, c1);
}

MINEMAP_INLINE void pixel_costs(const Frame& f, const RowIntervals& r, int first, short* cost) {
  const int groups = f.disparities / kLanes;
  const Interval &lf = r.left_filtered, &lr = r.left_raw, &rf = r.right_filtered, &rr = r.right_raw;
  for (int x = first; x < f.width; ++x) {
    const auto xi = static_cast<std::size_t>(x);
    const V16 fu = splat(lf.v[xi]), fu0 = splat(lf.lo[xi]), fu1 = splat(lf.hi[xi]);
    const V16 ru = splat(lr.v[xi]), ru0 = splat(lr.lo[xi]), ru1 = splat(lr.hi[xi]);
    const std::size_t base = static_cast<std::size_t>(f.width - 1 - x + f.disparities);
    short* out =
        cost + static_cast<std::size_t>(x - first) * static_cast<std::size_t>(f.disparities);
    for (int g = 0; g < groups; ++g) {
      const std::size_t k = base + static_cast<std::size_t>(g * kLanes);
      const V16 a = bt(fu, fu0, fu1, &rf.v[k], &rf.lo[k], &rf.hi[k]);
      const V16 b = bt(ru, ru0, ru1, &rr.v[k], &rr.lo[k], &rr.hi[k]);
      store(out + g * kLanes, a + (b >> 2));
    }
  }
}

// One path step: L(d) = C(d) + min(P(d), P(d -+ 1) + p1, min P + p2) - min P, for every
// disparity; returns min L. prev has sentinels at d = -1 and d = D.
MINEMAP_INLINE short path_step(const short* c, const short* prev, short prev_min, short* out,
                               int groups, V16 p1, V16 p2) {
  const V16 base = splat(prev_min), jump = base + p2;
  V16 lowest = splat(kSentinel);
  for (int g = 0; g < groups; ++g) {
    const int o = g * kLanes;
    const V16 m =
        vmin(vmin(load(prev + o), vmin(load(prev + o - 1), load(prev + o + 1)) + p1), jump);
    const V16 l = load(c + o) + m - base;
    store(out + o, l);
    lowest = vmin(lowest, l);
  }
  return hmin(lowest);
}

MINEMAP_INLINE short path_start(const short* c, short* out, int groups) {
  V16 lowest = splat(kSentinel);
  for (int g = 0; g < groups; ++g) {
    const V16 l = load(c + g * kLanes);
    store(out + g * kLanes, l);
    lowest = vmin(lowest, l);
  }
  return hmin(lowest);
}

// The block-summed costs of source row y for the valid columns into out (valid x D).
MINEMAP_INLINE void block_row(const Frame& f, const unsigned char* const images[4], int y,
                              RowIntervals& r, short* pixel_cost, short* out) {
  const int half = f.block / 2, first = std::max(0, f.x0 - half), groups = f.disparities / kLanes;
  const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(f.width);
  intervals(images[0] + row, f.width, f.disparities, false, r.left_filtered);
  intervals(images[1] + row, f.width, f.disparities, false, r.left_raw);
  intervals(images[2] + row, f.width, f.disparities, true, r.right_filtered);
  intervals(images[3] + row, f.width, f.disparities, true, r.right_raw);
  pixel_costs(f, r, first, pixel_cost);
  const int d = f.disparities;
  // A running sum along the row: add the column entering the block, drop the one leaving.
  for (int i = 0; i < f.valid; ++i) {
    const int x = f.x0 + i;
    short* o = out + static_cast<std::ptrdiff_t>(i) * d;
    if (i == 0) {
      for (int g = 0; g < groups * kLanes; g += kLanes) {
        V16 sum{};
        for (int k = -half; k <= half; ++k) {
          const int column = std::min(x + k, f.width - 1) - first;
          sum += load(pixel_cost + static_cast<std::ptrdiff_t>(column) * d + g);
        }
        store(o + g, sum);
      }
      continue;
    }
    const short* enter =
        pixel_cost + static_cast<std::ptrdiff_t>(std::min(x + half, f.width - 1) - first) * d;
    const short* leave = pixel_cost + static_cast<std::ptrdiff_t>(x - half - 1 - first) * d;
    const short* previous = o - d;
    for (int g = 0; g < groups * kLanes; g += kLanes)
      store(o + g, load(previous + g) + load(enter + g) - load(leave + g));
  }
}

// Winner-takes-all on the summed costs s of one pixel: the disparity in 1/16 px, or -1 where
// another disparity more than 1 px away comes within the uniqueness ratio; minimum in *best_cost.
MINEMAP_INLINE int winner(const short* s, int disparities, int uniqueness, int levels,
                          int* best_cost, int* best_disparity) {
  const int groups = disparities / kLanes;
  V16 best = splat(0x7fff), index{};
  for (int g = 0; g < groups; ++g) {
    const V16 v = load(s + g * kLanes);
    const V16 better = v < best;
    best = better ? v : best;
    index = better ? kIota + static_cast<short>(g * kLanes) : index;
  }
  // The lowest cost, and the lowest disparity with it (each lane kept its first).
  const int min_cost = hmin(best);
  const int d = hmin(best == splat(min_cost) ? index : splat(0x7fff));
  if (uniqueness > 0 && min_cost > 0) {
    const int threshold = uniqueness >= 100 ? 0x7fff : (min_cost * 100 - 1) / (100 - uniqueness);
    const V16 limit = splat(threshold), centre = splat(d);
    V16 rival{};
    for (int g = 0; g < groups; ++g) {
      const V16 distance = kIota + static_cast<short>(g * kLanes) - centre;
      const V16 far = (distance > 1) | (distance < -1);
      rival |= far & (load(s + g * kLanes) <= limit);
    }
    if (any(rival)) return -1;
  }
  *best_cost = min_cost;
  *best_disparity = d;
  if (d <= 0 || d >= disparities - 1) return d * levels;
  const int denominator = std::max(s[d - 1] + s[d + 1] - 2 * s[d], 1);
  return d * levels + ((s[d - 1] - s[d + 1]) * levels + denominator) / (denominator * 2);
}

struct Rows {
  int begin, output, end;  // swept from begin, written from output, up to end (exclusive)
};

MINEMAP_INLINE void prepare(const Frame& f, SemiGlobalMatcher::Workspace& ws) {
  const auto valid = static_cast<std::size_t>(f.valid), d = static_cast<std::size_t>(f.disparities);
  const auto path = valid * static_cast<std::size_t>(f.stride);
  ws.pixel_cost.resize(static_cast<std::size_t>(f.width) * d);
  ws.hsum.resize(static_cast<std::size_t>(f.block) * valid * d);
  ws.cost.resize(valid * d);
  ws.sum.resize(valid * d);
  ws.path_lr.assign(2 * static_cast<std::size_t>(f.stride), kSentinel);
  ws.path_rl.assign(2 * static_cast<std::size_t>(f.stride), kSentinel);
  for (int k = 0; k < 2; ++k) {
    ws.path_up[k].assign(path, kSentinel);
    ws.path_upleft[k].assign(path, kSentinel);
    ws.path_upright[k].assign(path, kSentinel);
    ws.min_up[k].resize(valid);
    ws.min_upleft[k].resize(valid);
    ws.min_upright[k].resize(valid);
  }
  ws.right_sum.resize(static_cast<std::size_t>(f.width) * d);
  ws.right_disparity.resize(static_cast<std::size_t>(f.width));
  ws.disparity16.resize(static_cast<std::size_t>(f.width));
}

// The running vertical block sum for row y (ring of hsum rows; rows mirrored... clamped).
// The block-row sum buffer that virtual row (may be negative) cycles through.
MINEMAP_INLINE short* hsum_slot(const Frame& f, SemiGlobalMatcher::Workspace& ws, std::size_t row,
                                int virtual_row) {
  return ws.hsum.data() +
         static_cast<std::size_t>(((virtual_row % f.block) + f.block) % f.block) * row;
}

MINEMAP_INLINE void advance_cost(const Frame& f, const unsigned char* const images[4], int y,
                                 bool start, RowIntervals& r, SemiGlobalMatcher::Workspace& ws) {
  const int half = f.block / 2;
  const std::size_t row =
      static_cast<std::size_t>(f.valid) * static_cast<std::size_t>(f.disparities);
  if (start) {
    std::fill(ws.cost.begin(), ws.cost.end(), short{0});
    for (int k = -half; k <= half; ++k) {
      short* h = hsum_slot(f, ws, row, y + k);
      block_row(f, images, std::clamp(y + k, 0, f.height - 1), r, ws.pixel_cost.data(), h);
      short* cost = ws.cost.data();
      for (std::size_t i = 0; i < row; i += kLanes) store(cost + i, load(cost + i) + load(h + i));
    }
    return;
  }
  short* h = hsum_slot(f, ws, row, y + half);  // holds row y - half - 1, which leaves the block
  short* cost = ws.cost.data();
  for (std::size_t i = 0; i < row; i += kLanes) store(cost + i, load(cost + i) - load(h + i));
  block_row(f, images, std::clamp(y + half, 0, f.height - 1), r, ws.pixel_cost.data(), h);
  for (std::size_t i = 0; i < row; i += kLanes) store(cost + i, load(cost + i) + load(h + i));
}

// Pixel i's run in a path buffer of `stride` shorts per pixel.
MINEMAP_INLINE short* path_at(std::vector<short>& buffer, int i, int stride) {
  return buffer.data() + static_cast<std::size_t>(i) * static_cast<std::size_t>(stride) + kPad;
}

// Left to right: the left, up, up-left and up-right paths of row y; their sum into ws.sum.
MINEMAP_INLINE void forward_sweep(const Frame& f, const SgmConfig& c, bool first_row, int cur,
                                  SemiGlobalMatcher::Workspace& ws) {
  const int groups = f.disparities / kLanes, prev = 1 - cur, stride = f.stride;
  const V16 p1 = splat(c.p1), p2 = splat(c.p2);
  short min_lr = 0;
  for (int i = 0; i < f.valid; ++i) {
    const std::size_t offset =
        static_cast<std::size_t>(i) * static_cast<std::size_t>(f.disparities);
    const short* cost = ws.cost.data() + offset;
    short* lr = ws.path_lr.data() + (i & 1) * stride + kPad;
    const short* lr_prev = ws.path_lr.data() + ((i + 1) & 1) * stride + kPad;
    min_lr = i == 0 ? path_start(cost, lr, groups)
                    : path_step(cost, lr_prev, min_lr, lr, groups, p1, p2);
    short* up = path_at(ws.path_up[cur], i, stride);
    const auto ui = static_cast<std::size_t>(i);
    ws.min_up[cur][ui] = first_row ? path_start(cost, up, groups)
                                   : path_step(cost, path_at(ws.path_up[prev], i, stride),
                                               ws.min_up[prev][ui], up, groups, p1, p2);
    short* sum = ws.sum.data() + offset;
    if (!c.diagonal_paths) {
      for (int o = 0; o < groups * kLanes; o += kLanes) store(sum + o, load(lr + o) + load(up + o));
      continue;
    }
    short* upleft = path_at(ws.path_upleft[cur], i, stride);
    short* upright = path_at(ws.path_upright[cur], i, stride);
    ws.min_upleft[cur][ui] = first_row || i == 0
                                 ? path_start(cost, upleft, groups)
                                 : path_step(cost, path_at(ws.path_upleft[prev], i - 1, stride),
                                             ws.min_upleft[prev][ui - 1], upleft, groups, p1, p2);
    ws.min_upright[cur][ui] =
        first_row || i == f.valid - 1
            ? path_start(cost, upright, groups)
            : path_step(cost, path_at(ws.path_upright[prev], i + 1, stride),
                        ws.min_upright[prev][ui + 1], upright, groups, p1, p2);
    for (int g = 0; g < groups; ++g) {
      const int o = g * kLanes;
      store(sum + o, load(lr + o) + load(up + o) + load(upleft + o) + load(upright + o));
    }
  }
}

// Right to left: the right path, added to the sum; with output, the winners of the row with
// the right view's disparities collected for the left-right check.
MINEMAP_INLINE void backward_sweep(const Frame& f, const SgmConfig& c, bool output,
                                   SemiGlobalMatcher::Workspace& ws) {
  const int groups = f.disparities / kLanes, stride = f.stride;
  const V16 p1 = splat(c.p1), p2 = splat(c.p2);
  const bool check = output && c.left_right_check;
  if (output) std::fill(ws.disparity16.begin(), ws.disparity16.end(), short{-1});
  if (check) std::fill(ws.right_sum.begin(), ws.right_sum.end(), short{0x7fff});
  const int d = f.disparities;
  short min_rl = 0;
  for (int i = f.valid - 1; i >= 0; --i) {
    const std::size_t offset = static_cast<std::size_t>(i) * static_cast<std::size_t>(d);
    const short* cost = ws.cost.data() + offset;
    short* rl = ws.path_rl.data() + (i & 1) * stride + kPad;
    const short* rl_prev = ws.path_rl.data() + ((i + 1) & 1) * stride + kPad;
    min_rl = i == f.valid - 1 ? path_start(cost, rl, groups)
                              : path_step(cost, rl_prev, min_rl, rl, groups, p1, p2);
    if (!output) continue;
    short* sum = ws.sum.data() + offset;
    for (int g = 0; g < groups; ++g)
      store(sum + g * kLanes, load(sum + g * kLanes) + load(rl + g * kLanes));
    const int x = f.x0 + i;
    if (check) {  // the same costs seen from the right view: right pixel x - k at disparity k
      short* right = ws.right_sum.data() + static_cast<std::ptrdiff_t>(x) * d;
      for (int k = 0; k < d; ++k) right[k * (1 - d)] = sum[k];
    }
    int best_cost = 0, best = 0;
    const int d16 = winner(sum, d, c.uniqueness_ratio, c.subpixel_levels, &best_cost, &best);
    if (d16 >= 0) ws.disparity16[static_cast<std::size_t>(x)] = static_cast<short>(d16);
  }
}

// The right view's disparities by winner-takes-all on the same aggregated costs, then every
// left disparity whose right pixel's disparity differs by more than max_diff (1/16 px units:
// max_diff px) is invalid, as is one whose right pixel found no unique disparity. Right pixels
// within num_disparities of the right edge lack part of their range: not checked.
MINEMAP_INLINE void check_row(const Frame& f, const SgmConfig& c,
                              SemiGlobalMatcher::Workspace& ws) {
  const int d = f.disparities, checked = f.width - d;
  for (int xr = 0; xr < checked; ++xr) {
    int cost = 0, best = 0;
    const int d16 = winner(ws.right_sum.data() + static_cast<std::ptrdiff_t>(xr) * d, d,
                           c.uniqueness_ratio, c.subpixel_levels, &cost, &best);
    ws.right_disparity[static_cast<std::size_t>(xr)] = static_cast<short>(d16);
  }
  const int tolerance = c.subpixel_levels * c.left_right_max_diff;
  for (int x = f.x0; x < f.width; ++x) {
    short& left = ws.disparity16[static_cast<std::size_t>(x)];
    if (left <= 0) continue;
    const int xr = x - (left + c.subpixel_levels / 2) / c.subpixel_levels;
    if (xr >= checked) continue;
    const int right = ws.right_disparity[static_cast<std::size_t>(xr)];
    if (xr < 0 || right < 0 || std::abs(right - left) > tolerance) left = -1;
  }
}

MINEMAP_CLONES void sweep_stripe(const Frame& f, const SgmConfig& c,
                                 const unsigned char* const images[4], Rows rows,
                                 SemiGlobalMatcher::Workspace& ws, cv::Mat& disparity) {
  prepare(f, ws);
  RowIntervals r;
  for (int y = rows.begin; y < rows.end; ++y) {
    const bool first = y == rows.begin, output = y >= rows.output;
    const int cur = (y - rows.begin) & 1;
    advance_cost(f, images, y, first, r, ws);
    forward_sweep(f, c, first, cur, ws);
    backward_sweep(f, c, output, ws);
    if (!output) continue;
    if (c.left_right_check) check_row(f, c, ws);
    float* out = disparity.ptr<float>(y);
    for (int x = 0; x < f.width; ++x) {
      const int d = x < f.x0 ? -1 : ws.disparity16[static_cast<std::size_t>(x)];
      out[x] = d > 0 ? static_cast<float>(d) / static_cast<float>(c.subpixel_levels) : 0.0f;
    }
  }
}

}  // namespace

SemiGlobalMatcher::SemiGlobalMatcher(SgmConfig config) : config_(config) {
  const SgmConfig& c = config_;
  if (c.num_disparities <= 0 || c.num_disparities % kLanes != 0)
    throw InputError("sgm: num_disparities " + std::to_string(c.num_disparities) +
                     " must be a positive multiple of 16");
  if (c.subpixel_levels != 16 && c.subpixel_levels != 32)
    throw InputError("sgm: subpixel_levels " + std::to_string(c.subpixel_levels) +
                     " must be 16 or 32");
  if (c.block_size < 1 || c.block_size % 2 == 0)
    throw InputError("sgm: block_size " + std::to_string(c.block_size) + " must be odd");
  // Five path costs, each at most the block cost plus p2, must fit in 16 bits.
  const int cap = std::max(c.pre_filter_cap, 15) | 1;
  const int block_cost = c.block_size * c.block_size * (2 * cap + 255 / 4);
  if (c.p1 < 0 || c.p2 < c.p1 || 5 * (block_cost + c.p2) >= kSentinel)
    throw InputError("sgm: block " + std::to_string(c.block_size) + ", p1 " + std::to_string(c.p1) +
                     ", p2 " + std::to_string(c.p2) + " overflow 16-bit path costs");
}

bool sgm_supports(const SgmConfig& c) {
  const int cap = std::max(c.pre_filter_cap, 15) | 1;
  const int block_cost = c.block_size * c.block_size * (2 * cap + 255 / 4);
  return c.num_disparities > 0 && c.num_disparities % kLanes == 0 && c.block_size % 2 == 1 &&
         (c.subpixel_levels == 16 || c.subpixel_levels == 32) && c.p1 >= 0 && c.p2 >= c.p1 &&
         5 * (block_cost + c.p2) < kSentinel;
}

cv::Mat SemiGlobalMatcher::compute(const cv::Mat& left, const cv::Mat& right) {
  if (left.empty() || left.size() != right.size() || left.type() != CV_8UC1 ||
      right.type() != CV_8UC1)
    throw InputError("sgm: the left and right images must be CV_8UC1 of equal size");
  const cv::Mat l = left.isContinuous() ? left : left.clone();
  const cv::Mat r = right.isContinuous() ? right : right.clone();
  Frame f{};
  f.width = left.cols;
  f.height = left.rows;
  f.disparities = config_.num_disparities;
  f.block = config_.block_size;
  f.cap = std::max(config_.pre_filter_cap, 15) | 1;
  f.x0 = std::min(f.disparities, f.width);
  f.valid = f.width - f.x0;
  f.stride = f.disparities + 2 * kPad;
  cv::Mat disparity(left.size(), CV_32FC1, cv::Scalar(0));
  if (f.valid <= 0) return disparity;
  prefilter(l, f.cap, left_filtered_);
  prefilter(r, f.cap, right_filtered_);
  const unsigned char* const images[4] = {left_filtered_.data(), l.data, right_filtered_.data(),
                                          r.data};
  const int stripes =
      std::max(1, (f.height + config_.stripe_rows / 2) / std::max(1, config_.stripe_rows));
  workspaces_.resize(static_cast<std::size_t>(stripes));
  tbb::parallel_for(0, stripes, [&](int s) {
    const int begin = s * f.height / stripes, end = (s + 1) * f.height / stripes;
    const Rows rows{std::max(0, begin - config_.stripe_overlap), begin, end};
    sweep_stripe(f, config_, images, rows, workspaces_[static_cast<std::size_t>(s)], disparity);
  });
  return disparity;
}

}  // namespace minemap::depth
