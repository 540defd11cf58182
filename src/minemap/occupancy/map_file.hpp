#pragma once
// minemap's own map file (.mmap): a versioned header, LZF-compressed blocks and an
// FNV-1a checksum. Children whose values are all unknown, clamp_min or clamp_max (as
// after max-likelihood compression) take 2 bits per voxel, other dense children 4 bytes.

#include <filesystem>

#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::occupancy {

inline constexpr std::uint32_t kMapFileVersion = 1;

// Written atomically: a failure never leaves a half-written file.
void save_map(const std::filesystem::path& file, const OccupancyMap& map);

// Throws InputError naming the file when it is missing, not a map, of another version,
// truncated or corrupt (checksum or compressed data).
[[nodiscard]] OccupancyMap load_map(const std::filesystem::path& file);

// The file's bytes, for sizes and tests.
[[nodiscard]] std::vector<unsigned char> encode_map(const OccupancyMap& map);
[[nodiscard]] OccupancyMap decode_map(const std::vector<unsigned char>& bytes,
                                      const std::filesystem::path& file);

}  // namespace minemap::occupancy
