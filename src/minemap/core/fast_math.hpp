#pragma once
// Rounding and bit counts without library calls: the baseline x86-64 target has no SSE4.1
// round instruction and no POPCNT, so std::floor, std::round, std::lround and std::popcount
// are calls or long sequences in the per-pixel kernels. These give the same results as the
// std functions for every finite input (large or non-finite ones take the std path).

#include <cmath>
#include <cstdint>

namespace minemap {

namespace detail {
inline constexpr double kExactIntegers =
    4503599627370496.0;  // 2^52: all doubles beyond are integers
}

[[nodiscard]] inline double fast_floor(double x) {
  if (!(std::abs(x) < detail::kExactIntegers)) return std::floor(x);
  const auto t = static_cast<double>(static_cast<std::int64_t>(x));  // towards zero
  return x < t ? t - 1.0 : t;
}

[[nodiscard]] inline double fast_ceil(double x) {
  if (!(std::abs(x) < detail::kExactIntegers)) return std::ceil(x);
  const auto t = static_cast<double>(static_cast<std::int64_t>(x));
  return x > t ? t + 1.0 : t;
}

// Halfway cases away from zero, like std::round.
[[nodiscard]] inline double fast_round(double x) {
  if (!(std::abs(x) < detail::kExactIntegers)) return std::round(x);
  const auto t = static_cast<double>(static_cast<std::int64_t>(x));
  const double fraction = x - t;  // exact
  if (fraction >= 0.5) return t + 1.0;
  if (fraction <= -0.5) return t - 1.0;
  return t;
}

// std::lround(x) for |x| < 2^31 (the caller guarantees the range): halfway cases away from zero.
[[nodiscard]] inline std::int32_t round_to_int(double x) {
  const auto t = static_cast<std::int32_t>(x);  // towards zero
  const double fraction = x - static_cast<double>(t);
  return t + (fraction >= 0.5 ? 1 : 0) - (fraction <= -0.5 ? 1 : 0);
}

// std::popcount by the bit-parallel sum (a dozen instructions; libgcc's fallback is a call
// with a table lookup per byte).
[[nodiscard]] constexpr int popcount64(std::uint64_t x) {
  x -= (x >> 1) & 0x5555555555555555ULL;
  x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0fULL;
  return static_cast<int>((x * 0x0101010101010101ULL) >> 56);
}

// floor(x) as an integer for |x| < 2^31 (the caller guarantees the range).
[[nodiscard]] inline std::int32_t floor_to_int(float x) {
  const auto t = static_cast<std::int32_t>(x);
  return x < static_cast<float>(t) ? t - 1 : t;
}

}  // namespace minemap
