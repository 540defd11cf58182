// libFuzzer harness: io::decode_png_fast against OpenCV. The first byte picks the flag
// (colour, grey, unchanged); whenever the fast decoder returns an image, OpenCV must decode the
// same bytes to the same image (a difference aborts, which libFuzzer reports as a crash).
// Each whole chunk's CRC is made good first, so that mutations reach past the chunk checks.
#include <libdeflate.h>

#include <cstdlib>
#include <opencv2/imgcodecs.hpp>

#include "fuzz_support.hpp"
#include "minemap/io/png_decode.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static constexpr int kFlags[3] = {cv::IMREAD_COLOR, cv::IMREAD_GRAYSCALE, cv::IMREAD_UNCHANGED};
  const int flags = kFlags[data[0] % 3];
  std::vector<unsigned char> bytes(data + 1, data + size);
  for (std::size_t at = 8; at + 12 <= bytes.size();) {
    const std::size_t length = (std::size_t{bytes[at]} << 24) | (std::size_t{bytes[at + 1]} << 16) |
                               (std::size_t{bytes[at + 2]} << 8) | bytes[at + 3];
    if (length > bytes.size() - at - 12) break;
    const std::uint32_t crc = libdeflate_crc32(0, &bytes[at + 4], length + 4);
    for (int i = 0; i < 4; ++i) {
      bytes[at + 8 + length + static_cast<std::size_t>(i)] =
          static_cast<unsigned char>(crc >> (24 - 8 * i));
    }
    at += length + 12;
  }
  const std::optional<cv::Mat> fast = minemap::io::decode_png_fast(bytes, flags);
  if (!fast) return 0;
  cv::Mat reference;
  try {
    reference = cv::imdecode(bytes, flags);
  } catch (const cv::Exception&) {
  }
  if (reference.empty() || reference.type() != fast->type() || reference.size() != fast->size() ||
      cv::norm(reference, *fast, cv::NORM_INF) != 0.0) {
    std::abort();
  }
  return 0;
}
