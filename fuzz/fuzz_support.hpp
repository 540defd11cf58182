#pragma once
// What every harness shares: the input as a real file, and the rule that only InputError is
// an expected outcome (any other exception escapes to libFuzzer, which reports it as a crash).

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "minemap/core/error.hpp"
#include "minemap/io/binary_buffer.hpp"

namespace minemap::fuzz {

// A scratch folder of this process, so parallel fuzzing jobs (-jobs=N) do not collide.
inline const std::filesystem::path& scratch_folder() {
  static const std::filesystem::path folder = [] {
    auto path =
        std::filesystem::temp_directory_path() / ("minemap-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(path);
    return path;
  }();
  return folder;
}

// Writes bytes to <scratch>/<name> (the readers look at the extension) and returns the path.
inline std::filesystem::path write_input(const std::uint8_t* data, std::size_t size,
                                         std::string_view name) {
  const std::filesystem::path file = scratch_folder() / std::string(name);
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return file;
}

// The input with its last 8 bytes replaced by the FNV-1a checksum of the rest, so mutations
// reach the decoder instead of stopping at the checksum of minemap's binary formats.
inline std::vector<unsigned char> with_checksum(const std::uint8_t* data, std::size_t size) {
  std::vector<unsigned char> bytes(data, data + size);
  if (bytes.size() >= 8) {
    const std::uint64_t sum = io::fnv1a(bytes.data(), bytes.size() - 8);
    std::memcpy(bytes.data() + bytes.size() - 8, &sum, 8);
  }
  return bytes;
}

// The config harnesses' first byte picks the format: even .yaml, odd .json.
inline std::string config_extension(std::uint8_t selector) {
  return selector % 2 == 0 ? ".yaml" : ".json";
}

// The TUM list harness's rgb.txt and depth.txt: the input split at its first form feed (the
// whole input twice when it has none).
using Bytes = std::span<const std::uint8_t>;
inline std::pair<Bytes, Bytes> split_lists(Bytes input) {
  for (std::size_t i = 0; i < input.size(); ++i) {
    if (input[i] == '\f') return {input.first(i), input.subspan(i + 1)};
  }
  return {input, input};
}

// Runs the parser; an InputError is the documented answer to bad input.
template <class Parse>
int expect_only_input_errors(Parse&& parse) {
  try {
    parse();
  } catch (const InputError&) {
  }
  return 0;
}

}  // namespace minemap::fuzz
