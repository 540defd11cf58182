#pragma once
// PCL's PCD v0.7 point clouds: DATA ascii, binary and binary_compressed (LZF,
// field-major). Reads x y z, rgb/rgba and normal_x/y/z; other fields are skipped.

#include <filesystem>

#include "minemap/geometry/point_cloud.hpp"

namespace minemap::io {

enum class PcdFormat { kAscii, kBinary, kBinaryCompressed };

// Points with a non-finite coordinate (PCL's "no return") are dropped.
// Throws InputError naming the file for a bad header, missing x/y/z, corrupt
// compression or a body shorter than POINTS records.
[[nodiscard]] PointCloud read_pcd(const std::filesystem::path& file);

void write_pcd(const std::filesystem::path& file, const PointCloud& cloud,
               PcdFormat format = PcdFormat::kBinary);

}  // namespace minemap::io
