#include "minemap/io/png_decode.hpp"

#include <libdeflate.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <vector>

namespace minemap::io {

namespace {

constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
// Larger images go to OpenCV, which has its own limits.
constexpr std::uint32_t kMaxEdge = 1u << 15;
constexpr std::uint64_t kMaxPixels = std::uint64_t{1} << 26;

enum class ColorType : std::uint8_t { kGray = 0, kRgb = 2 };

struct Header {
  std::uint32_t width = 0, height = 0;
  int bit_depth = 0;
  ColorType color = ColorType::kGray;
  [[nodiscard]] int channels() const { return color == ColorType::kRgb ? 3 : 1; }
  [[nodiscard]] std::size_t pixel_bytes() const {
    return static_cast<std::size_t>(channels() * bit_depth / 8);
  }
  [[nodiscard]] std::size_t row_bytes() const { return width * pixel_bytes(); }
};

std::uint32_t big_endian32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

// The header of a kind this decoder takes, or nothing.
std::optional<Header> parse_header(std::span<const unsigned char> data) {
  if (data.size() != 13) return std::nullopt;
  Header h;
  h.width = big_endian32(data.data());
  h.height = big_endian32(data.data() + 4);
  h.bit_depth = data[8];
  const int color = data[9];
  const bool plain = data[10] == 0 && data[11] == 0 && data[12] == 0;  // deflate, adaptive, flat
  if (!plain || h.width == 0 || h.height == 0 || h.width > kMaxEdge || h.height > kMaxEdge ||
      std::uint64_t{h.width} * h.height > kMaxPixels) {
    return std::nullopt;
  }
  if (color == 2 && h.bit_depth == 8) {
    h.color = ColorType::kRgb;
  } else if (color == 0 && (h.bit_depth == 8 || h.bit_depth == 16)) {
    h.color = ColorType::kGray;
  } else {
    return std::nullopt;
  }
  return h;
}

struct Parsed {
  Header header;
  std::vector<unsigned char> joined;      // the IDAT chunks' data, where there are several
  std::span<const unsigned char> stream;  // the zlib stream
};

// Walks the chunks, checking each CRC; nothing where the file is not one this decoder takes.
std::optional<Parsed> parse_chunks(std::span<const unsigned char> bytes) {
  if (bytes.size() < 8 || !std::equal(kSignature, kSignature + 8, bytes.begin())) {
    return std::nullopt;
  }
  Parsed parsed;
  bool have_header = false, ended = false, idat_ended = false;
  std::vector<std::span<const unsigned char>> idat;
  std::size_t at = 8;
  while (!ended) {
    if (bytes.size() - at < 12) return std::nullopt;
    const std::uint32_t length = big_endian32(&bytes[at]);
    if (length > bytes.size() - at - 12) return std::nullopt;
    const unsigned char* type = &bytes[at + 4];
    const std::span<const unsigned char> data(type + 4, length);
    if (libdeflate_crc32(0, type, std::size_t{length} + 4) != big_endian32(type + 4 + length)) {
      return std::nullopt;
    }
    at += std::size_t{length} + 12;
    // Chunk types are four ASCII letters (libpng refuses others).
    if (!std::all_of(type, type + 4, [](unsigned char c) {
          return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z');
        })) {
      return std::nullopt;
    }
    const bool critical = (type[0] & 0x20) == 0;
    const bool is_idat = std::memcmp(type, "IDAT", 4) == 0;
    // The image data chunks follow one another (libpng refuses a chunk between them).
    if (!idat.empty() && !is_idat && !idat_ended) idat_ended = true;
    if (is_idat && idat_ended) return std::nullopt;
    if (!have_header) {
      if (std::memcmp(type, "IHDR", 4) != 0) return std::nullopt;
      const std::optional<Header> header = parse_header(data);
      if (!header) return std::nullopt;
      parsed.header = *header;
      have_header = true;
    } else if (is_idat) {
      idat.push_back(data);
    } else if (std::memcmp(type, "IEND", 4) == 0) {
      ended = true;
    } else if (std::memcmp(type, "tRNS", 4) == 0) {
      return std::nullopt;  // OpenCV turns transparency into an alpha channel
    } else if (std::memcmp(type, "PLTE", 4) == 0) {
      // A suggested palette is allowed beside RGB, not beside grey.
      if (parsed.header.color != ColorType::kRgb) return std::nullopt;
    } else if (critical) {
      return std::nullopt;
    }
  }
  if (idat.empty()) return std::nullopt;
  if (idat.size() == 1) {
    parsed.stream = idat.front();
  } else {
    for (const auto& chunk : idat)
      parsed.joined.insert(parsed.joined.end(), chunk.begin(), chunk.end());
    parsed.stream = parsed.joined;
  }
  return parsed;
}

inline int paeth(int a, int b, int c) {
  const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

// The byte of a pixel's file bytes (RGB, big-endian samples) that goes to each place of
// OpenCV's (BGR, the machine's order): the row filters work byte by byte on like bytes of
// neighbouring pixels, so they can be undone in OpenCV's order directly.
template <int kBpp>
constexpr std::array<int, kBpp> kOpenCvPlace = [] {
  std::array<int, kBpp> place{};
  for (int k = 0; k < kBpp; ++k) place[k] = k;
  const bool swap16 = kBpp == 2 && std::endian::native == std::endian::little;
  if (kBpp == 3 || swap16) std::swap(place[0], place[kBpp - 1]);
  return place;
}();

// Undoes filter `filter` of one row: in holds the filtered file bytes, out gets the pixels in
// OpenCV's order, prior is the row above in OpenCV's order (zeros above the first row). out may
// start before in within the same buffer (the rows are moved down in place): each pixel's bytes
// are read before its place is written, and later pixels lie further on in both. False for an
// unknown filter.
template <int kBpp>
bool unfilter_row(int filter, const unsigned char* in, unsigned char* out,
                  const unsigned char* prior, std::size_t pixels) {
  if (filter < 0 || filter > 4) return false;
  constexpr std::array<int, kBpp> place = kOpenCvPlace<kBpp>;
  std::array<int, kBpp> left{}, up_left{};  // neighbours of like bytes, 0 before the row
  for (std::size_t p = 0; p < pixels; ++p) {
    std::array<int, kBpp> value;
    for (int k = 0; k < kBpp; ++k) value[k] = in[p * kBpp + k];
    for (int k = 0; k < kBpp; ++k) {
      const int up = prior[p * kBpp + place[k]];
      const int predicted = filter == 0   ? 0
                            : filter == 1 ? left[k]
                            : filter == 2 ? up
                            : filter == 3 ? (left[k] + up) >> 1
                                          : paeth(left[k], up, up_left[k]);
      left[k] = (value[k] + predicted) & 0xff;
      up_left[k] = up;
      out[p * kBpp + place[k]] = static_cast<unsigned char>(left[k]);
    }
  }
  return true;
}

bool unfilter_row(std::size_t bpp, int filter, const unsigned char* in, unsigned char* out,
                  const unsigned char* prior, std::size_t pixels) {
  switch (bpp) {
    case 1:
      return unfilter_row<1>(filter, in, out, prior, pixels);
    case 2:
      return unfilter_row<2>(filter, in, out, prior, pixels);
    default:
      return unfilter_row<3>(filter, in, out, prior, pixels);
  }
}

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

// The image, or nothing. The stream is inflated into the image's own buffer (a filter byte
// ahead of each row), and the rows are undone and moved down in place.
std::optional<cv::Mat> inflate_and_unfilter(const Parsed& parsed) {
  const Header& h = parsed.header;
  const std::size_t row_bytes = h.row_bytes(), bpp = h.pixel_bytes();
  const std::size_t inflated = h.height * (row_bytes + 1);
  const int depth = h.bit_depth == 16 ? CV_16U : CV_8U;
  const std::size_t sample_bytes = h.bit_depth / 8;
  cv::Mat buffer(1, static_cast<int>((inflated + sample_bytes - 1) / sample_bytes), depth);
  auto* data = buffer.ptr<unsigned char>(0);
  const std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> inflater(
      libdeflate_alloc_decompressor());
  if (!inflater) return std::nullopt;
  // The stream must fill the image exactly and end with the data (libpng refuses the rest).
  std::size_t in_size = 0, out_size = 0;
  if (libdeflate_zlib_decompress_ex(inflater.get(), parsed.stream.data(), parsed.stream.size(),
                                    data, inflated, &in_size, &out_size) != LIBDEFLATE_SUCCESS ||
      out_size != inflated || in_size != parsed.stream.size()) {
    return std::nullopt;
  }
  const std::vector<unsigned char> zeros(row_bytes, 0);
  const unsigned char* prior = zeros.data();
  for (std::size_t y = 0; y < h.height; ++y) {
    const unsigned char* in = data + y * (row_bytes + 1);
    unsigned char* out = data + y * row_bytes;
    if (!unfilter_row(bpp, in[0], in + 1, out, prior, h.width)) return std::nullopt;
    prior = out;
  }
  const int samples = static_cast<int>(h.height * h.width) * h.channels();
  return buffer.colRange(0, samples).reshape(h.channels(), static_cast<int>(h.height));
}

}  // namespace

std::optional<cv::Mat> decode_png_fast(std::span<const unsigned char> bytes, int flags) {
  const std::optional<Parsed> parsed = parse_chunks(bytes);
  if (!parsed) return std::nullopt;
  const Header& h = parsed->header;
  // What OpenCV returns for each flag, for the kinds taken here: colour asks for 8-bit BGR,
  // greyscale for 8-bit grey (OpenCV's own weights for colour), unchanged for the file's kind.
  const bool taken =
      flags == cv::IMREAD_UNCHANGED || (flags == cv::IMREAD_COLOR && h.color == ColorType::kRgb) ||
      (flags == cv::IMREAD_GRAYSCALE && h.color == ColorType::kGray && h.bit_depth == 8);
  if (!taken) return std::nullopt;
  return inflate_and_unfilter(*parsed);
}

}  // namespace minemap::io
