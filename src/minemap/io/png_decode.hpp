#pragma once
// A fast PNG decoder for the images recordings are made of: non-interlaced 8-bit RGB and 8- or
// 16-bit grey, as RGB-D cameras, TUM and `minemap sim` write them. It inflates with libdeflate
// (whole-buffer, about twice as fast as zlib's streaming inflate on 640x480 frames) and
// unfilters the rows itself. Every other kind of PNG (palette, alpha, transparency, interlace,
// another bit depth), and any file it finds fault with, is left to OpenCV: it returns nothing
// then, and the caller decodes with cv::imdecode, so that errors keep OpenCV's judgement.
//
// What it returns equals cv::imdecode's result with the same flags: BGR for colour, the
// samples' native byte order for 16 bits.

#include <opencv2/core.hpp>
#include <optional>
#include <span>

namespace minemap::io {

// bytes: a whole file; flags: cv::IMREAD_COLOR, cv::IMREAD_GRAYSCALE or cv::IMREAD_UNCHANGED.
// Nothing where the file is not one of the kinds above, or is not a valid PNG.
[[nodiscard]] std::optional<cv::Mat> decode_png_fast(std::span<const unsigned char> bytes,
                                                     int flags);

}  // namespace minemap::io
