#pragma once
// Reading and writing images at the pipeline's boundary, with checks that name the file.

#include <filesystem>
#include <opencv2/core.hpp>

namespace minemap::io {

// CV_8UC3 (BGR); grey images are expanded. Throws InputError if missing or undecodable.
[[nodiscard]] cv::Mat read_color_image(const std::filesystem::path& file);
// CV_8UC1. Throws InputError if missing or undecodable.
[[nodiscard]] cv::Mat read_gray_image(const std::filesystem::path& file);
// 16-bit single-channel PNG to CV_32FC1 metres (value / scale; 0 stays 0 = invalid).
// Throws InputError if missing, undecodable, 8-bit or multi-channel.
[[nodiscard]] cv::Mat read_depth_png(const std::filesystem::path& file, double depth_scale);
// CV_32FC1 metres to 16-bit units (rounded). Beyond 65535 units (13.1 m at 5000 per metre),
// NaN, infinite, zero or negative -> 0, "no reading": a depth that cannot be stored is never
// written as a surface at the limit.
[[nodiscard]] cv::Mat depth_to_u16(const cv::Mat& depth_m, double depth_scale);
// Encodes by the file's extension and writes atomically.
void write_image(const std::filesystem::path& file, const cv::Mat& image);

}  // namespace minemap::io
