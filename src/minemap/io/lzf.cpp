#include "minemap/io/lzf.hpp"

#include <array>
#include <cstring>

#include "minemap/core/error.hpp"

namespace minemap::io {

// Format: a control byte c < 32 starts a literal run of c + 1 bytes; otherwise
// len = c >> 5 (7 means "add the next byte"), the back-reference distance is
// ((c & 31) << 8 | next byte) + 1 and len + 2 bytes are copied from there.

std::vector<unsigned char> lzf_decompress(std::span<const unsigned char> input,
                                          std::size_t expected_size) {
  auto corrupt = [] { return InputError("LZF data is corrupt"); };
  // No input byte expands to more than 88 (a 3-byte back-reference copies 264): a larger
  // expected size is a corrupt header, not an allocation to make.
  constexpr std::size_t kMaxExpansion = 88;
  if (expected_size / kMaxExpansion > input.size()) throw corrupt();
  std::vector<unsigned char> out;
  out.reserve(expected_size);
  std::size_t i = 0;
  while (i < input.size()) {
    const unsigned ctrl = input[i++];
    if (ctrl < 32) {
      const std::size_t run = ctrl + 1;
      if (run > input.size() - i || out.size() + run > expected_size) throw corrupt();
      out.insert(out.end(), input.begin() + static_cast<long>(i),
                 input.begin() + static_cast<long>(i + run));
      i += run;
      continue;
    }
    std::size_t length = ctrl >> 5;
    if (length == 7) {
      if (i >= input.size()) throw corrupt();
      length += input[i++];
    }
    if (i >= input.size()) throw corrupt();
    const std::size_t distance = ((ctrl & 31u) << 8 | input[i++]) + 1;
    length += 2;
    if (distance > out.size() || out.size() + length > expected_size) throw corrupt();
    const std::size_t from = out.size() - distance;
    for (std::size_t k = 0; k < length; ++k) out.push_back(out[from + k]);
  }
  if (out.size() != expected_size) throw corrupt();
  return out;
}

std::vector<unsigned char> lzf_compress(std::span<const unsigned char> input) {
  constexpr std::size_t kMaxDistance = 8192, kMaxLength = 264, kHashBits = 14;
  std::vector<unsigned char> out;
  out.reserve(input.size() + input.size() / 32 + 1);
  std::vector<std::size_t> table(std::size_t{1} << kHashBits, SIZE_MAX);
  std::array<unsigned char, 32> literals{};
  std::size_t literal_count = 0;
  auto flush_literals = [&] {
    if (literal_count == 0) return;
    out.push_back(static_cast<unsigned char>(literal_count - 1));
    out.insert(out.end(), literals.begin(), literals.begin() + static_cast<long>(literal_count));
    literal_count = 0;
  };
  std::size_t i = 0;
  while (i < input.size()) {
    if (i + 2 < input.size()) {
      const std::uint32_t key = input[i] << 16 | input[i + 1] << 8 | input[i + 2];
      const std::size_t slot = (key * 2654435761u) >> (32 - kHashBits);
      const std::size_t ref = table[slot];
      table[slot] = i;
      if (ref != SIZE_MAX && i - ref <= kMaxDistance &&
          std::memcmp(&input[ref], &input[i], 3) == 0) {
        std::size_t length = 3;
        const std::size_t max_length = std::min(kMaxLength, input.size() - i);
        while (length < max_length && input[ref + length] == input[i + length]) ++length;
        flush_literals();
        const std::size_t distance = i - ref - 1;
        const std::size_t code = length - 2;
        if (code < 7) {
          out.push_back(static_cast<unsigned char>(code << 5 | distance >> 8));
        } else {
          out.push_back(static_cast<unsigned char>(7 << 5 | distance >> 8));
          out.push_back(static_cast<unsigned char>(code - 7));
        }
        out.push_back(static_cast<unsigned char>(distance & 0xff));
        i += length;
        continue;
      }
    }
    literals[literal_count++] = input[i++];
    if (literal_count == literals.size()) flush_literals();
  }
  flush_literals();
  return out;
}

}  // namespace minemap::io
