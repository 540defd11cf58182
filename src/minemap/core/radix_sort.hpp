#pragma once
// Sorting of unsigned 64-bit keys by least significant digit first, several times faster
// than std::sort from a few thousand keys on.

#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

namespace minemap {

// Sorts keys that use their lowest total_bits bits (1 to 64) and drops duplicates. In as
// few digits of at most 16 bits as the keys need; a digit that is the same in every key is
// skipped. Below 4096 keys, std::sort.
inline void sort_unique(std::vector<std::uint64_t>& keys, int total_bits) {
  if (keys.size() < 4096) {
    std::sort(keys.begin(), keys.end());
  } else {
    const int digits = (total_bits + 15) / 16;
    const int width = (total_bits + digits - 1) / digits;
    const std::uint64_t digit_mask = (std::uint64_t{1} << width) - 1;
    std::uint64_t differ = 0;
    for (const std::uint64_t k : keys) differ |= k ^ keys.front();
    std::vector<std::uint64_t> other(keys.size());
    std::vector<std::uint32_t> count(std::size_t{1} << width);
    for (int shift = 0; shift < total_bits; shift += width) {
      if (((differ >> shift) & digit_mask) == 0) continue;
      std::fill(count.begin(), count.end(), 0);
      for (const std::uint64_t k : keys) ++count[(k >> shift) & digit_mask];
      std::uint32_t sum = 0;
      for (std::uint32_t& c : count) sum += std::exchange(c, sum);
      for (const std::uint64_t k : keys) other[count[(k >> shift) & digit_mask]++] = k;
      keys.swap(other);
    }
  }
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
}

}  // namespace minemap
