#pragma once
// Counter-based random numbers: every value is a pure function of (seed, stream,
// index), so renders are identical for any thread count or frame order.

#include <cmath>
#include <cstdint>
#include <vector>

#include "minemap/core/fast_math.hpp"

namespace minemap::sim {

// SplitMix64's finalizer: a bijective 64-bit mix with good avalanche.
[[nodiscard]] constexpr std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

[[nodiscard]] constexpr std::uint64_t hash_key(std::uint64_t seed, std::uint64_t stream,
                                               std::uint64_t index) {
  return mix64(mix64(seed ^ mix64(stream)) ^ index);
}

// Uniform in [0, 1) from the top 24 bits.
[[nodiscard]] inline float unit_float(std::uint64_t bits) {
  return static_cast<float>(bits >> 40) * (1.0f / 16777216.0f);
}

// Zero-mean, unit-variance noise from one hash: the sum of four 16-bit uniforms
// (Irwin-Hall, n = 4) rescaled; close to Gaussian within +-3.46 sigma.
[[nodiscard]] inline float gaussian_like(std::uint64_t bits) {
  float sum = 0.0f;
  for (int i = 0; i < 4; ++i) {
    sum += static_cast<float>((bits >> (16 * i)) & 0xffffu) * (1.0f / 65536.0f);
  }
  return (sum - 2.0f) * 1.7320508f;  // variance of the sum is 4/12
}

// Smooth 3D value noise in [0, 1] from a periodic 64^3 lattice of seeded values
// (table lookups, trilinear with smoothstep weights).
class NoiseTable {
 public:
  explicit NoiseTable(std::uint64_t seed) : values_(kSize * kSize * kSize) {
    for (std::size_t i = 0; i < values_.size(); ++i)
      values_[i] = unit_float(mix64(seed ^ mix64(i)));
  }
  [[nodiscard]] float operator()(float x, float y, float z) const {
    std::uint32_t ix = 0, iy = 0, iz = 0;
    const float tx = lattice(x, ix), ty = lattice(y, iy), tz = lattice(z, iz);
    const float sx = tx * tx * (3.0f - 2.0f * tx), sy = ty * ty * (3.0f - 2.0f * ty),
                sz = tz * tz * (3.0f - 2.0f * tz);
    const std::uint32_t jx = (ix + 1) & kMask, jy = (iy + 1) & kMask, jz = (iz + 1) & kMask;
    auto at = [this](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
      return values_[(c * kSize + b) * kSize + a];
    };
    auto lerp = [](float a, float b, float t) { return a + (b - a) * t; };
    const float z0 = lerp(lerp(at(ix, iy, iz), at(jx, iy, iz), sx),
                          lerp(at(ix, jy, iz), at(jx, jy, iz), sx), sy);
    const float z1 = lerp(lerp(at(ix, iy, jz), at(jx, iy, jz), sx),
                          lerp(at(ix, jy, jz), at(jx, jy, jz), sx), sy);
    return lerp(z0, z1, sz);
  }

 private:
  static constexpr std::uint32_t kSize = 64, kMask = kSize - 1;
  // x - floor(x), and floor(x) on the periodic lattice.
  [[nodiscard]] static float lattice(float x, std::uint32_t& cell) {
    if (std::abs(x) < 8388608.0f) {  // 2^23: beyond, every float is an integer
      const std::int32_t i = floor_to_int(x);
      cell = static_cast<std::uint32_t>(i) & kMask;
      return x - static_cast<float>(i);
    }
    const float f = std::floor(x);
    cell = static_cast<std::uint32_t>(static_cast<std::int64_t>(f)) & kMask;
    return x - f;
  }
  std::vector<float> values_;
};

}  // namespace minemap::sim
