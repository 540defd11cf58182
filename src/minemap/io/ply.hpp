#pragma once
// PLY point clouds: ASCII and binary little-endian; x y z with optional
// red green blue (uchar) and nx ny nz. Other elements and properties are skipped.

#include <filesystem>

#include "minemap/geometry/point_cloud.hpp"

namespace minemap::io {

enum class PlyFormat { kAscii, kBinaryLittleEndian };

// Throws InputError naming the file for a bad header, missing x/y/z, a big-endian
// file, or data that ends before the header's vertex count.
[[nodiscard]] PointCloud read_ply(const std::filesystem::path& file);

// Written atomically. Colours and normals are written when the cloud has them.
void write_ply(const std::filesystem::path& file, const PointCloud& cloud,
               PlyFormat format = PlyFormat::kBinaryLittleEndian);

}  // namespace minemap::io
