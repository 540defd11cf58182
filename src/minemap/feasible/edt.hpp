#pragma once
// Exact squared Euclidean distance transforms on integer grids, separable along each axis
// (Felzenszwalb and Huttenlocher's lower envelope of parabolas). Values are squared
// distances in cells; kFar marks "no site within the cap".

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace minemap::feasible {

inline constexpr std::int32_t kFar = std::numeric_limits<std::int32_t>::max() / 4;

// In place along one line (f[i] at stride): f[i] <- min_j (i - j)^2 + f[j], then values
// above cap become kFar. Scratch buffers are the caller's, sized n and n + 1.
struct EnvelopeScratch {
  std::vector<std::int32_t> values, sites;
  std::vector<double> bounds;
  void reserve(std::size_t n) {
    values.resize(n);
    sites.resize(n);
    bounds.resize(n + 1);
  }
};

inline void squared_distance_1d(std::int32_t* f, std::size_t n, std::ptrdiff_t stride,
                                std::int32_t cap, EnvelopeScratch& s) {
  s.reserve(n);
  // The parabolas of finite values: site q with height f[q].
  std::size_t k = 0;
  bool any = false;
  for (std::size_t q = 0; q < n; ++q) {
    const std::int32_t fq = f[static_cast<std::ptrdiff_t>(q) * stride];
    s.values[q] = fq;
    if (fq >= kFar) continue;
    const auto iq = static_cast<double>(q);
    if (!any) {
      any = true;
      s.sites[0] = static_cast<std::int32_t>(q);
      s.bounds[0] = -std::numeric_limits<double>::infinity();
      s.bounds[1] = std::numeric_limits<double>::infinity();
      continue;
    }
    double z = 0.0;
    for (;;) {  // bounds[0] is -inf: the loop stops at k == 0 at the latest
      const std::int32_t p = s.sites[k];
      const auto ip = static_cast<double>(p);
      z = ((fq + iq * iq) - (s.values[p] + ip * ip)) / (2.0 * (iq - ip));
      if (z > s.bounds[k]) break;
      --k;
    }
    ++k;
    s.sites[k] = static_cast<std::int32_t>(q);
    s.bounds[k] = z;
    s.bounds[k + 1] = std::numeric_limits<double>::infinity();
  }
  if (!any) return;  // every value stays kFar
  k = 0;
  for (std::size_t q = 0; q < n; ++q) {
    const auto iq = static_cast<double>(q);
    while (s.bounds[k + 1] < iq) ++k;
    const std::int64_t d = static_cast<std::int64_t>(q) - s.sites[k];
    const std::int64_t v = d * d + s.values[s.sites[k]];
    f[static_cast<std::ptrdiff_t>(q) * stride] = v > cap ? kFar : static_cast<std::int32_t>(v);
  }
}

}  // namespace minemap::feasible
