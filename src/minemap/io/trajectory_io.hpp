#pragma once
// TUM trajectory files: "timestamp tx ty tz qx qy qz qw" per line, '#' comments.

#include <filesystem>

#include "minemap/geometry/rigid3.hpp"

namespace minemap::io {

// Throws InputError naming file:line for a wrong field count, a non-number, NaN,
// a quaternion whose norm is off 1 by more than 1e-2, or a timestamp not after the
// previous one. Quaternions within tolerance are renormalized.
[[nodiscard]] Trajectory read_tum_trajectory(const std::filesystem::path& file);

// Written atomically, 9 significant decimals, with a header comment.
void write_tum_trajectory(const std::filesystem::path& file, const Trajectory& trajectory);

}  // namespace minemap::io
