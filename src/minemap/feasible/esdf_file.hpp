#pragma once
// The distance field's file: magic "MNMPESDF", version, resolution, cap, the unknown rule,
// the blocks (coordinates and 512 squared distances each) and an FNV-1a checksum.

#include <filesystem>

#include "minemap/feasible/distance_field.hpp"

namespace minemap::feasible {

inline constexpr std::uint32_t kEsdfFileVersion = 1;

// Written atomically.
void save_distance_field(const std::filesystem::path& file, const DistanceField& field);
// Throws InputError naming the file when it is missing, not a distance field, of another
// version, truncated or corrupt.
[[nodiscard]] DistanceField load_distance_field(const std::filesystem::path& file);

}  // namespace minemap::feasible
