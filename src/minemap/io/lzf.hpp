#pragma once
// LZF, the byte-oriented LZ77 variant PCD's binary_compressed format uses.

#include <cstdint>
#include <span>
#include <vector>

namespace minemap::io {

// Returns the decompressed bytes; throws InputError("...corrupt...") when the
// stream refers outside its output or does not yield exactly expected_size bytes.
[[nodiscard]] std::vector<unsigned char> lzf_decompress(std::span<const unsigned char> input,
                                                        std::size_t expected_size);

[[nodiscard]] std::vector<unsigned char> lzf_compress(std::span<const unsigned char> input);

}  // namespace minemap::io
