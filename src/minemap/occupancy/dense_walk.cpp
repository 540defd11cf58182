// Eight lanes hold one walk each; a round advances every lane by the smallest number of
// steps any lane has left (no per-step exit test), then refills the lanes that finished.
// The arithmetic is traverse_segment's, operation for operation (a double compare per
// axis pair, a double add on the chosen axis), so the AVX-512, AVX2 and portable kernels
// give the same voxels; the kernel is chosen from the CPU at run time.

#include "minemap/occupancy/dense_walk.hpp"

#include <immintrin.h>

#include <algorithm>
#include <atomic>
#include <limits>
#include <stdexcept>

namespace minemap::occupancy {

namespace {

constexpr int kLanes = 8;
constexpr std::int64_t kIdle = std::numeric_limits<std::int64_t>::max();

// The lanes' walk state, axis-major so that each axis is one 8-wide row.
struct alignas(64) Lanes {
  double t[3][kLanes], t_delta[3][kLanes];
  std::int64_t delta[3][kLanes];
  std::int64_t index[kLanes];  // outside [0, size) is outside the grid
  std::int64_t left[kLanes];
};

// Puts the next walk with steps into lane l, or parks the lane on marks[size].
void load_lane(Lanes& lanes, int l, const WalkStart* walks, std::size_t count, std::size_t& next,
               std::size_t size) {
  while (next < count && walks[next].steps <= 0) ++next;
  if (next == count) {
    for (int i = 0; i < 3; ++i) {
      lanes.t[i][l] = lanes.t_delta[i][l] = 0.0;
      lanes.delta[i][l] = 0;
    }
    lanes.index[l] = static_cast<std::int64_t>(size);
    lanes.left[l] = kIdle;
    return;
  }
  const WalkStart& w = walks[next++];
  for (int i = 0; i < 3; ++i) {
    lanes.t[i][l] = w.t[i];
    lanes.t_delta[i][l] = w.t_delta[i];
    lanes.delta[i][l] = w.delta[i];
  }
  lanes.index[l] = static_cast<std::int64_t>(w.index);
  lanes.left[l] = w.steps;
}

// Marks the voxels of the lanes' current step (at[l] is already clamped to size).
inline void mark(const std::int64_t* at, std::uint8_t* marks, std::uint8_t free_mark) {
#pragma GCC unroll 8
  for (int l = 0; l < kLanes; ++l) {
    std::atomic_ref<std::uint8_t> cell(marks[at[l]]);
    if (cell.load(std::memory_order_relaxed) == 0) cell.store(free_mark, std::memory_order_relaxed);
  }
}

// The portable kernel: traverse_segment's step, lane by lane.
void advance_portable(Lanes& lanes, std::int64_t n, std::uint8_t* marks, std::size_t size,
                      std::uint8_t free_mark) {
  const auto limit = static_cast<std::uint64_t>(size);
  for (std::int64_t s = 0; s < n; ++s) {
    std::int64_t at[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      at[l] =
          static_cast<std::int64_t>(std::min(static_cast<std::uint64_t>(lanes.index[l]), limit));
    }
    mark(at, marks, free_mark);
    for (int l = 0; l < kLanes; ++l) {
      double* t[3] = {&lanes.t[0][l], &lanes.t[1][l], &lanes.t[2][l]};
      const int dim = *t[0] < *t[1] ? (*t[0] < *t[2] ? 0 : 2) : (*t[1] < *t[2] ? 1 : 2);
      lanes.index[l] += lanes.delta[dim][l];
      *t[dim] += lanes.t_delta[dim][l];
    }
  }
}

// AVX2: two 4-wide halves. A step along an axis adds t_delta and delta masked by the
// axis' choice, which is traverse_segment's choice: x if tx < ty and tx < tz, else y if
// ty < tz, else z.
__attribute__((target("avx2"))) void advance_avx2(Lanes& lanes, std::int64_t n, std::uint8_t* marks,
                                                  std::size_t size, std::uint8_t free_mark) {
  __m256d t[2][3], dt[2][3];
  __m256i d[2][3], index[2];
  for (int h = 0; h < 2; ++h) {
    for (int i = 0; i < 3; ++i) {
      t[h][i] = _mm256_load_pd(&lanes.t[i][4 * h]);
      dt[h][i] = _mm256_load_pd(&lanes.t_delta[i][4 * h]);
      d[h][i] = _mm256_load_si256(reinterpret_cast<const __m256i*>(&lanes.delta[i][4 * h]));
    }
    index[h] = _mm256_load_si256(reinterpret_cast<const __m256i*>(&lanes.index[4 * h]));
  }
  const __m256i limit = _mm256_set1_epi64x(static_cast<std::int64_t>(size));
  const __m256i minus_one = _mm256_set1_epi64x(-1);
  alignas(32) std::int64_t at[kLanes];
  for (std::int64_t s = 0; s < n; ++s) {
    for (int h = 0; h < 2; ++h) {
      const __m256i inside = _mm256_and_si256(_mm256_cmpgt_epi64(index[h], minus_one),
                                              _mm256_cmpgt_epi64(limit, index[h]));
      _mm256_store_si256(reinterpret_cast<__m256i*>(&at[4 * h]),
                         _mm256_blendv_epi8(limit, index[h], inside));
    }
    mark(at, marks, free_mark);
    for (int h = 0; h < 2; ++h) {
      const __m256d x_before_y = _mm256_cmp_pd(t[h][0], t[h][1], _CMP_LT_OQ);
      const __m256d sx = _mm256_and_pd(x_before_y, _mm256_cmp_pd(t[h][0], t[h][2], _CMP_LT_OQ));
      const __m256d sy = _mm256_andnot_pd(x_before_y, _mm256_cmp_pd(t[h][1], t[h][2], _CMP_LT_OQ));
      const __m256d sz = _mm256_andnot_pd(_mm256_or_pd(sx, sy), _mm256_castsi256_pd(minus_one));
      const __m256d s3[3] = {sx, sy, sz};
      for (int i = 0; i < 3; ++i) {
        t[h][i] = _mm256_add_pd(t[h][i], _mm256_and_pd(dt[h][i], s3[i]));
        index[h] =
            _mm256_add_epi64(index[h], _mm256_and_si256(d[h][i], _mm256_castpd_si256(s3[i])));
      }
    }
  }
  for (int h = 0; h < 2; ++h) {
    for (int i = 0; i < 3; ++i) _mm256_store_pd(&lanes.t[i][4 * h], t[h][i]);
    _mm256_store_si256(reinterpret_cast<__m256i*>(&lanes.index[4 * h]), index[h]);
  }
}

// AVX-512: one 8-wide vector, the choices as mask registers.
__attribute__((target("avx512f"))) void advance_avx512(Lanes& lanes, std::int64_t n,
                                                       std::uint8_t* marks, std::size_t size,
                                                       std::uint8_t free_mark) {
  __m512d t[3], dt[3];
  __m512i d[3];
  for (int i = 0; i < 3; ++i) {
    t[i] = _mm512_load_pd(lanes.t[i]);
    dt[i] = _mm512_load_pd(lanes.t_delta[i]);
    d[i] = _mm512_load_si512(lanes.delta[i]);
  }
  __m512i index = _mm512_load_si512(lanes.index);
  const __m512i limit = _mm512_set1_epi64(static_cast<std::int64_t>(size));
  alignas(64) std::int64_t at[kLanes];
  for (std::int64_t s = 0; s < n; ++s) {
    // Unsigned: a negative index is huge, so outside too.
    const __mmask8 inside = _mm512_cmplt_epu64_mask(index, limit);
    const __m512i clamped = _mm512_mask_blend_epi64(inside, limit, index);
    _mm512_store_si512(at, clamped);
    mark(at, marks, free_mark);
    const __mmask8 x_before_y = _mm512_cmp_pd_mask(t[0], t[1], _CMP_LT_OQ);
    const __mmask8 sx = x_before_y & _mm512_cmp_pd_mask(t[0], t[2], _CMP_LT_OQ);
    const __mmask8 sy =
        static_cast<__mmask8>(~x_before_y) & _mm512_cmp_pd_mask(t[1], t[2], _CMP_LT_OQ);
    const __mmask8 sz = static_cast<__mmask8>(~(sx | sy));
    t[0] = _mm512_mask_add_pd(t[0], sx, t[0], dt[0]);
    t[1] = _mm512_mask_add_pd(t[1], sy, t[1], dt[1]);
    t[2] = _mm512_mask_add_pd(t[2], sz, t[2], dt[2]);
    index = _mm512_mask_add_epi64(index, sx, index, d[0]);
    index = _mm512_mask_add_epi64(index, sy, index, d[1]);
    index = _mm512_mask_add_epi64(index, sz, index, d[2]);
  }
  for (int i = 0; i < 3; ++i) _mm512_store_pd(lanes.t[i], t[i]);
  _mm512_store_si512(lanes.index, index);
}

using Advance = void (*)(Lanes&, std::int64_t, std::uint8_t*, std::size_t, std::uint8_t);

Advance advance_for(WalkKernel kernel) {
  if (!supported(kernel)) throw std::invalid_argument("walk kernel not supported by this CPU");
  switch (kernel) {
    case WalkKernel::kAvx512:
      return advance_avx512;
    case WalkKernel::kAvx2:
      return advance_avx2;
    case WalkKernel::kPortable:
      return advance_portable;
    case WalkKernel::kBest:
      break;
  }
  if (__builtin_cpu_supports("avx512f")) return advance_avx512;
  if (__builtin_cpu_supports("avx2")) return advance_avx2;
  return advance_portable;
}

}  // namespace

bool supported(WalkKernel kernel) {
  switch (kernel) {
    case WalkKernel::kAvx512:
      return __builtin_cpu_supports("avx512f");
    case WalkKernel::kAvx2:
      return __builtin_cpu_supports("avx2");
    default:
      return true;
  }
}

void walk_free(const WalkStart* walks, std::size_t count, std::uint8_t* marks, std::size_t size,
               std::uint8_t free_mark, WalkKernel kernel) {
  const Advance advance = advance_for(kernel);
  Lanes lanes;
  std::size_t next = 0;
  for (int l = 0; l < kLanes; ++l) load_lane(lanes, l, walks, count, next, size);
  for (;;) {
    const std::int64_t n = *std::min_element(lanes.left, lanes.left + kLanes);
    if (n == kIdle) return;
    advance(lanes, n, marks, size, free_mark);
    for (int l = 0; l < kLanes; ++l) {
      if (lanes.left[l] == kIdle) continue;
      lanes.left[l] -= n;
      if (lanes.left[l] == 0) load_lane(lanes, l, walks, count, next, size);
    }
  }
}

}  // namespace minemap::occupancy
