#include "minemap/io/image_io.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/png_decode.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

namespace {

// A PNG whose last chunk is not IEND was cut short. Told apart before decoding, since libpng
// prints its own complaint to stderr on a truncated file.
bool is_truncated_png(const std::vector<unsigned char>& bytes) {
  static constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  static constexpr unsigned char kEnd[8] = {0, 0, 0, 0, 'I', 'E', 'N', 'D'};
  if (bytes.size() < 8 || !std::equal(kSignature, kSignature + 8, bytes.begin())) return false;
  return bytes.size() < 8 + 12 || !std::equal(kEnd, kEnd + 8, bytes.end() - 12);
}

// The whole file in one read (a stream iterator reads it a byte at a time).
std::vector<unsigned char> read_bytes(const fs::path& file) {
  std::ifstream stream(file, std::ios::binary | std::ios::ate);
  if (!stream) throw InputError(at_file(file, "cannot open image"));
  const std::streamsize size = stream.tellg();
  std::vector<unsigned char> bytes(static_cast<std::size_t>(std::max<std::streamsize>(size, 0)));
  stream.seekg(0);
  if (!stream.read(reinterpret_cast<char*>(bytes.data()), size)) {
    throw InputError(at_file(file, "cannot read image"));
  }
  return bytes;
}

// cv::imread cannot tell "missing" from "corrupt", and prints to stderr; decode
// from memory instead so each case gets its own message.
cv::Mat decode(const fs::path& file, int flags) {
  if (!fs::exists(file)) throw InputError(at_file(file, "image not found"));
  const std::vector<unsigned char> bytes = read_bytes(file);
  if (bytes.empty()) throw InputError(at_file(file, "image file is empty"));
  if (is_truncated_png(bytes)) {
    throw InputError(
        at_file(file, "cannot decode image (truncated PNG: no IEND chunk at its end)"));
  }
  if (std::optional<cv::Mat> fast = decode_png_fast(bytes, flags)) return std::move(*fast);
  cv::Mat image;
  try {
    image = cv::imdecode(bytes, flags);
  } catch (const cv::Exception& e) {
    throw InputError(at_file(file, "cannot decode image (corrupt or truncated)"));
  }
  if (image.empty()) throw InputError(at_file(file, "cannot decode image (corrupt or truncated)"));
  return image;
}

}  // namespace

cv::Mat read_color_image(const fs::path& file) { return decode(file, cv::IMREAD_COLOR); }

cv::Mat read_gray_image(const fs::path& file) { return decode(file, cv::IMREAD_GRAYSCALE); }

cv::Mat read_depth_png(const fs::path& file, double depth_scale) {
  const cv::Mat raw = decode(file, cv::IMREAD_UNCHANGED);
  if (raw.channels() != 1) {
    throw InputError(at_file(
        file, "depth image has " + std::to_string(raw.channels()) + " channels, expected 1"));
  }
  if (raw.depth() != CV_16U) {
    throw InputError(at_file(file, raw.depth() == CV_8U ? "depth image is 8-bit, expected 16-bit"
                                                        : "depth image is not 16-bit unsigned"));
  }
  cv::Mat depth_m;
  raw.convertTo(depth_m, CV_32F, 1.0 / depth_scale);
  return depth_m;
}

cv::Mat depth_to_u16(const cv::Mat& depth_m, double depth_scale) {
  CV_Assert(depth_m.type() == CV_32FC1);
  cv::Mat raw(depth_m.size(), CV_16UC1);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* in = depth_m.ptr<float>(v);
    auto* out = raw.ptr<std::uint16_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      // NaN fails both comparisons; +inf and anything that rounds past 65535 is no reading.
      const double units = std::isfinite(in[u]) && in[u] > 0.0f ? in[u] * depth_scale + 0.5 : 0.0;
      out[u] = units < 65536.0 ? static_cast<std::uint16_t>(units) : std::uint16_t{0};
    }
  }
  return raw;
}

void write_image(const fs::path& file, const cv::Mat& image) {
  std::vector<unsigned char> bytes;
  const std::string extension = file.extension().string();
  if (!cv::imencode(extension, image, bytes)) {
    throw InputError(at_file(file, "cannot encode image as " + extension));
  }
  write_atomically(file, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()), std::ssize(bytes));
  });
}

}  // namespace minemap::io
