#pragma once
// Exact squared Euclidean distance transforms on integer grids, separable along each axis
// (Felzenszwalb and Huttenlocher's lower envelope of parabolas). Values are squared
// distances in cells; kFar marks "no site within the cap".

#include <cstdint>
#include <limits>
#include <vector>

namespace minemap::feasible {

inline constexpr std::int32_t kFar = std::numeric_limits<std::int32_t>::max() / 4;

// In place along one line (f[i] at stride): f[i] <- min_j (i - j)^2 + f[j], then values
// above cap become kFar. Scratch buffers are the caller's.
//
// Integer arithmetic throughout: where the parabolas of sites p < q meet is the rational
// (F(q) - F(p)) / 2 (q - p) with F(i) = f[i] + i^2, and its comparisons are made by cross
// multiplication in 64 bits, so no division and no rounding.
struct EnvelopeScratch {
  std::vector<std::int32_t> values, sites;
  void reserve(std::size_t n) {
    values.resize(n);
    sites.resize(n);
  }
};

inline void squared_distance_1d(std::int32_t* f, std::size_t n, std::ptrdiff_t stride,
                                std::int32_t cap, EnvelopeScratch& s) {
  s.reserve(n);
  const auto F = [&](std::int64_t i) { return s.values[static_cast<std::size_t>(i)] + i * i; };
  // The lower envelope's parabolas, left to right: sites[0..count).
  std::size_t count = 0;
  for (std::size_t q = 0; q < n; ++q) {
    const std::int32_t fq = f[static_cast<std::ptrdiff_t>(q) * stride];
    s.values[q] = fq;
    if (fq >= kFar) continue;
    const auto iq = static_cast<std::int64_t>(q);
    const std::int64_t fq2 = F(iq);
    // Drop the last parabola while q's meets the one before it no later than it did:
    // (F(q) - F(p)) / (q - p) <= (F(p) - F(r)) / (p - r).
    while (count >= 2) {
      const std::int64_t p = s.sites[count - 1], r = s.sites[count - 2];
      if ((fq2 - F(p)) * (p - r) > (F(p) - F(r)) * (iq - p)) break;
      --count;
    }
    s.sites[count++] = static_cast<std::int32_t>(q);
  }
  if (count == 0) return;  // every value stays kFar
  std::size_t k = 0;
  for (std::size_t q = 0; q < n; ++q) {
    const auto iq = static_cast<std::int64_t>(q);
    // Move on while the next parabola takes over before q: (F(b) - F(a)) < 2 q (b - a).
    while (k + 1 < count) {
      const std::int64_t a = s.sites[k], b = s.sites[k + 1];
      if (F(b) - F(a) >= 2 * iq * (b - a)) break;
      ++k;
    }
    const std::int64_t d = iq - s.sites[k];
    const std::int64_t v = d * d + s.values[static_cast<std::size_t>(s.sites[k])];
    f[static_cast<std::ptrdiff_t>(q) * stride] = v > cap ? kFar : static_cast<std::int32_t>(v);
  }
}

}  // namespace minemap::feasible
