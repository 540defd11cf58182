// The libm-free rounding of the render kernels agrees with std::floor, std::ceil
// and std::round everywhere, halfway cases and the edges of the exact range included.

#include "minemap/core/fast_math.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>
#include <vector>

#include "minemap/core/radix_sort.hpp"
#include "minemap/sim/random.hpp"

namespace minemap::sim {
namespace {

std::vector<double> probes() {
  const double big = 4503599627370496.0;  // 2^52
  std::vector<double> x = {0.0,
                           -0.0,
                           0.5,
                           -0.5,
                           1.5,
                           -1.5,
                           2.5,
                           -2.5,
                           0.49999999999999994,
                           -0.49999999999999994,
                           1e-300,
                           -1e-300,
                           big - 0.5,
                           -(big - 0.5),
                           big,
                           -big,
                           2.0 * big + 2.0,
                           1e300,
                           -1e300,
                           std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity()};
  for (std::uint64_t i = 0; i < 200000; ++i) {
    const double u = unit_float(mix64(i)) - 0.5;
    const double scale = std::ldexp(1.0, static_cast<int>(mix64(i + 7) % 60) - 8);
    x.push_back(u * scale);
    x.push_back(std::nextafter(std::round(u * scale) + 0.5, 0.0));  // just below a half
  }
  return x;
}

TEST(SimFastMath, RoundingMatchesTheStandardFunctions) {
  for (const double x : probes()) {
    EXPECT_EQ(fast_floor(x), std::floor(x)) << x;
    EXPECT_EQ(fast_ceil(x), std::ceil(x)) << x;
    EXPECT_EQ(fast_round(x), std::round(x)) << x;
  }
  EXPECT_TRUE(std::isnan(fast_round(std::numeric_limits<double>::quiet_NaN())));
}

TEST(SimFastMath, FloatFloorToIntMatchesTheStandardFloor) {
  for (std::uint64_t i = 0; i < 200000; ++i) {
    const float x = (unit_float(mix64(i)) - 0.5f) * 2.0e6f;
    EXPECT_EQ(floor_to_int(x), static_cast<std::int32_t>(std::floor(x))) << x;
  }
  for (const float x : {0.0f, -0.0f, -0.5f, -1.0f, -1.00001f, 0.99999994f, 2147483520.0f}) {
    EXPECT_EQ(floor_to_int(x), static_cast<std::int32_t>(std::floor(x))) << x;
  }
}

TEST(SimFastMath, RoundToIntMatchesLround) {
  for (const double x : probes()) {
    if (!(std::abs(x) < 2.0e9)) continue;  // the range round_to_int is for
    EXPECT_EQ(round_to_int(x), std::lround(x)) << x;
  }
}

TEST(SimFastMath, Popcount64MatchesStdPopcount) {
  for (std::uint64_t i = 0; i < 200000; ++i) {
    const std::uint64_t x = mix64(i) & mix64(i + 1);  // fewer bits set, and every count
    EXPECT_EQ(popcount64(x), std::popcount(x)) << x;
    EXPECT_EQ(popcount64(~x), std::popcount(~x)) << x;
  }
  EXPECT_EQ(popcount64(0), 0);
  EXPECT_EQ(popcount64(~std::uint64_t{0}), 64);
}

// The radix sort against std::sort + std::unique: key widths from one digit to four, with
// duplicates, constant digits, and sizes on both sides of the std::sort threshold.
TEST(RadixSort, SortsAndDropsDuplicatesLikeStdSort) {
  std::uint64_t state = 11;
  for (const int bits : {1, 13, 16, 17, 28, 40, 63, 64}) {
    for (const std::size_t n :
         {std::size_t{0}, std::size_t{100}, std::size_t{5000}, std::size_t{70000}}) {
      std::vector<std::uint64_t> keys(n);
      const std::uint64_t mask = bits == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << bits) - 1;
      for (std::uint64_t& k : keys) {
        k = mix64(++state) & mask;
        if (bits > 20) k &= ~(std::uint64_t{0xFF} << 8);  // a digit's bits constant
      }
      for (std::size_t i = 0; i + 7 < n; i += 7) keys[i + 3] = keys[i];  // duplicates
      std::vector<std::uint64_t> expected = keys;
      std::sort(expected.begin(), expected.end());
      expected.erase(std::unique(expected.begin(), expected.end()), expected.end());
      sort_unique(keys, bits);
      EXPECT_EQ(keys, expected) << bits << " bits, " << n << " keys";
    }
  }
}

}  // namespace
}  // namespace minemap::sim
