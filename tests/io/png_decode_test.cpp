// The fast PNG decoder against OpenCV's: equal images for every kind it takes, under every row
// filter, and nothing (OpenCV's turn) for the kinds it leaves and for damaged files.

#include "minemap/io/png_decode.hpp"

#include <gtest/gtest.h>
#include <libdeflate.h>

#include <cstdint>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

namespace minemap::io {
namespace {

using Bytes = std::vector<unsigned char>;

// Gradients, flat patches and noise, so that an encoder's adaptive filter choice varies.
cv::Mat test_image(int rows, int cols, int type, unsigned seed) {
  cv::Mat image(rows, cols, type);
  std::mt19937 random(seed);
  const int channels = image.channels();
  const double top = image.depth() == CV_16U ? 65535.0 : 255.0;
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      for (int c = 0; c < channels; ++c) {
        double v = top * (0.5 + 0.4 * std::sin(0.07 * x + 0.11 * y + c));
        if ((x / 8 + y / 8) % 3 == 0) v = top * 0.25;                        // flat
        if ((x / 5) % 4 == 1) v += static_cast<double>(random() % 40) - 20;  // noise
        v = std::clamp(v, 0.0, top);
        if (image.depth() == CV_16U) {
          image.ptr<std::uint16_t>(y)[x * channels + c] = static_cast<std::uint16_t>(v);
        } else {
          image.ptr<std::uint8_t>(y)[x * channels + c] = static_cast<std::uint8_t>(v);
        }
      }
    }
  }
  return image;
}

void expect_same(const cv::Mat& a, const cv::Mat& b, const std::string& what) {
  ASSERT_EQ(a.type(), b.type()) << what;
  ASSERT_EQ(a.size(), b.size()) << what;
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << what;
}

void put32(Bytes& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8)
    out.push_back(static_cast<unsigned char>(v >> shift));
}

void put_chunk(Bytes& out, const char* type, const Bytes& data) {
  put32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data.begin(), data.end());
  put32(out, libdeflate_crc32(0, &out[start], data.size() + 4));
}

std::uint8_t paeth_predictor(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return static_cast<std::uint8_t>(pa <= pb && pa <= pc ? a : pb <= pc ? b : c);
}

struct HandMade {
  int filter_of_row_offset = 0;        // row y uses filter (y + offset) % 5
  std::size_t idat_split = 0;          // IDAT chunks of this many bytes; 0: one chunk
  int interlace = 0;                   // written in the header only
  bool transparency = false;           // a tRNS chunk
  bool palette = false;                // a (suggested) PLTE chunk
  int filter_override = -1;            // a filter byte for every row (an invalid one, say)
  const char* between_idat = nullptr;  // a chunk of this type between the first two IDATs
  bool trailing_data = false;          // bytes after the zlib stream, in the last IDAT
};

// A PNG written here from the format's definition, with a chosen filter per row, so that all
// five filters are exercised whatever an encoder would pick. image: 8UC3 (as RGB bytes) or 16UC1
// (big-endian) or 8UC1.
Bytes hand_made_png(const cv::Mat& image, const HandMade& options) {
  const int channels = image.channels(), bytes_per_sample = image.elemSize1() == 2 ? 2 : 1;
  const std::size_t bpp = static_cast<std::size_t>(channels * bytes_per_sample);
  const std::size_t row_bytes = bpp * static_cast<std::size_t>(image.cols);
  Bytes raw_rows, filtered;
  for (int y = 0; y < image.rows; ++y) {  // the file's byte order
    for (int x = 0; x < image.cols; ++x) {
      for (int c = 0; c < channels; ++c) {
        if (bytes_per_sample == 2) {
          const std::uint16_t v = image.ptr<std::uint16_t>(y)[x];
          raw_rows.push_back(static_cast<unsigned char>(v >> 8));
          raw_rows.push_back(static_cast<unsigned char>(v & 0xff));
        } else {
          raw_rows.push_back(
              image.ptr<std::uint8_t>(y)[x * channels + (channels == 3 ? 2 - c : c)]);
        }
      }
    }
  }
  const Bytes zeros(row_bytes, 0);
  for (int y = 0; y < image.rows; ++y) {
    const unsigned char* row = &raw_rows[static_cast<std::size_t>(y) * row_bytes];
    const unsigned char* prior = y == 0 ? zeros.data() : row - row_bytes;
    const int filter = (y + options.filter_of_row_offset) % 5;
    filtered.push_back(static_cast<unsigned char>(
        options.filter_override >= 0 ? options.filter_override : filter));
    for (std::size_t i = 0; i < row_bytes; ++i) {
      const int a = i >= bpp ? row[i - bpp] : 0, b = prior[i], c = i >= bpp ? prior[i - bpp] : 0;
      const int predicted = filter == 0   ? 0
                            : filter == 1 ? a
                            : filter == 2 ? b
                            : filter == 3 ? (a + b) / 2
                                          : paeth_predictor(a, b, c);
      filtered.push_back(static_cast<unsigned char>(row[i] - predicted));
    }
  }
  libdeflate_compressor* compressor = libdeflate_alloc_compressor(6);
  Bytes stream(libdeflate_zlib_compress_bound(compressor, filtered.size()));
  stream.resize(libdeflate_zlib_compress(compressor, filtered.data(), filtered.size(),
                                         stream.data(), stream.size()));
  libdeflate_free_compressor(compressor);

  Bytes png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  Bytes header;
  put32(header, static_cast<std::uint32_t>(image.cols));
  put32(header, static_cast<std::uint32_t>(image.rows));
  header.push_back(static_cast<unsigned char>(8 * bytes_per_sample));
  header.push_back(channels == 3 ? 2 : 0);
  header.insert(header.end(), {0, 0, static_cast<unsigned char>(options.interlace)});
  put_chunk(png, "IHDR", header);
  if (options.palette) put_chunk(png, "PLTE", {0, 0, 0, 255, 255, 255});
  if (options.transparency)
    put_chunk(png, "tRNS", channels == 3 ? Bytes{0, 1, 0, 2, 0, 3} : Bytes{0, 7});
  if (options.trailing_data) stream.insert(stream.end(), {1, 2, 3});
  const std::size_t split = options.idat_split > 0 ? options.idat_split : stream.size();
  for (std::size_t at = 0; at < stream.size(); at += split) {
    if (at == split && options.between_idat != nullptr) put_chunk(png, options.between_idat, {7});
    put_chunk(
        png, "IDAT",
        Bytes(stream.begin() + static_cast<std::ptrdiff_t>(at),
              stream.begin() + static_cast<std::ptrdiff_t>(std::min(stream.size(), at + split))));
  }
  put_chunk(png, "IEND", {});
  return png;
}

Bytes encoded(const cv::Mat& image, std::vector<int> params) {
  Bytes bytes;
  EXPECT_TRUE(cv::imencode(".png", image, bytes, params));
  return bytes;
}

TEST(PngDecode, EqualsOpenCvForEveryKindItTakesAndEveryEncoderSetting) {
  int checked = 0;
  for (const int type : {CV_8UC3, CV_8UC1, CV_16UC1}) {
    for (const cv::Size size :
         {cv::Size(1, 1), cv::Size(3, 2), cv::Size(17, 5), cv::Size(160, 120)}) {
      const cv::Mat image =
          test_image(size.height, size.width, type, static_cast<unsigned>(checked));
      for (const int level : {0, 1, 6, 9}) {
        for (const int strategy :
             {cv::IMWRITE_PNG_STRATEGY_DEFAULT, cv::IMWRITE_PNG_STRATEGY_FILTERED,
              cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY, cv::IMWRITE_PNG_STRATEGY_RLE,
              cv::IMWRITE_PNG_STRATEGY_FIXED}) {
          const Bytes png = encoded(
              image, {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, strategy});
          const std::string what = "type " + std::to_string(type) + " " +
                                   std::to_string(size.width) + "x" + std::to_string(size.height) +
                                   " level " + std::to_string(level) + " strategy " +
                                   std::to_string(strategy);
          const std::optional<cv::Mat> unchanged = decode_png_fast(png, cv::IMREAD_UNCHANGED);
          ASSERT_TRUE(unchanged.has_value()) << what;
          expect_same(*unchanged, cv::imdecode(png, cv::IMREAD_UNCHANGED), what);
          const int own_flag = type == CV_8UC3 ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE;
          if (type != CV_16UC1) {
            const std::optional<cv::Mat> own = decode_png_fast(png, own_flag);
            ASSERT_TRUE(own.has_value()) << what;
            expect_same(*own, cv::imdecode(png, own_flag), what);
          }
          ++checked;
        }
      }
    }
  }
  EXPECT_EQ(checked, 3 * 4 * 4 * 5);
}

TEST(PngDecode, UndoesEachOfTheFiveRowFiltersAcrossSplitDataChunks) {
  for (const int type : {CV_8UC3, CV_8UC1, CV_16UC1}) {
    const cv::Mat image = test_image(23, 31, type, 7);
    for (int offset = 0; offset < 5; ++offset) {
      for (const std::size_t split : {std::size_t{0}, std::size_t{1}, std::size_t{97}}) {
        const Bytes png =
            hand_made_png(image, {.filter_of_row_offset = offset, .idat_split = split});
        const std::string what = "type " + std::to_string(type) + " offset " +
                                 std::to_string(offset) + " split " + std::to_string(split);
        const std::optional<cv::Mat> fast = decode_png_fast(png, cv::IMREAD_UNCHANGED);
        ASSERT_TRUE(fast.has_value()) << what;
        expect_same(*fast, image, what);
        expect_same(*fast, cv::imdecode(png, cv::IMREAD_UNCHANGED), what);
      }
    }
    // A suggested palette beside RGB changes nothing; beside grey it is OpenCV's to judge.
    const Bytes with_palette = hand_made_png(image, {.palette = true});
    EXPECT_EQ(decode_png_fast(with_palette, cv::IMREAD_UNCHANGED).has_value(), type == CV_8UC3);
  }
}

TEST(PngDecode, LeavesOtherKindsAndOtherRequestsToOpenCv) {
  const cv::Mat rgb = test_image(9, 11, CV_8UC3, 1), grey = test_image(9, 11, CV_8UC1, 2),
                deep = test_image(9, 11, CV_16UC1, 3);
  EXPECT_FALSE(decode_png_fast(encoded(test_image(9, 11, CV_8UC4, 4), {}), cv::IMREAD_UNCHANGED));
  EXPECT_FALSE(decode_png_fast(encoded(test_image(9, 11, CV_16UC3, 5), {}), cv::IMREAD_UNCHANGED));
  EXPECT_FALSE(decode_png_fast(encoded(rgb, {}), cv::IMREAD_GRAYSCALE));  // OpenCV's weights
  EXPECT_FALSE(decode_png_fast(encoded(grey, {}), cv::IMREAD_COLOR));
  EXPECT_FALSE(decode_png_fast(encoded(deep, {}), cv::IMREAD_GRAYSCALE));
  EXPECT_FALSE(decode_png_fast(hand_made_png(rgb, {.interlace = 1}), cv::IMREAD_UNCHANGED));
  EXPECT_FALSE(decode_png_fast(hand_made_png(rgb, {.transparency = true}), cv::IMREAD_UNCHANGED));
  EXPECT_FALSE(decode_png_fast(hand_made_png(grey, {.transparency = true}), cv::IMREAD_UNCHANGED));
  Bytes jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", rgb, jpeg));
  EXPECT_FALSE(decode_png_fast(jpeg, cv::IMREAD_COLOR));
  EXPECT_FALSE(decode_png_fast(Bytes{}, cv::IMREAD_COLOR));
}

TEST(PngDecode, FindsNothingInADamagedFile) {
  const cv::Mat rgb = test_image(40, 30, CV_8UC3, 9);
  const Bytes png = hand_made_png(rgb, {});
  ASSERT_TRUE(decode_png_fast(png, cv::IMREAD_COLOR));
  // A flipped bit anywhere after the signature: a chunk's CRC (or length) no longer holds.
  for (std::size_t at = 8; at < png.size(); at += 37) {
    Bytes damaged = png;
    damaged[at] ^= 0x10;
    EXPECT_FALSE(decode_png_fast(damaged, cv::IMREAD_COLOR)) << "byte " << at;
  }
  for (const std::size_t cut : {png.size() - 1, png.size() - 12, png.size() / 2, std::size_t{20}}) {
    EXPECT_FALSE(decode_png_fast(Bytes(png.begin(), png.begin() + static_cast<std::ptrdiff_t>(cut)),
                                 cv::IMREAD_COLOR))
        << "cut at " << cut;
  }
  // Valid chunks, but an unknown row filter, or a zlib stream for another height.
  EXPECT_FALSE(decode_png_fast(hand_made_png(rgb, {.filter_override = 5}), cv::IMREAD_COLOR));
  // What libpng refuses (the differential fuzz harness, fuzz/png_fuzzer.cpp, found the first):
  // another chunk between the image data chunks, data after the zlib stream, a chunk type
  // that is not four letters.
  EXPECT_TRUE(decode_png_fast(hand_made_png(rgb, {.idat_split = 500}), cv::IMREAD_COLOR));
  EXPECT_FALSE(decode_png_fast(hand_made_png(rgb, {.idat_split = 500, .between_idat = "tEXt"}),
                               cv::IMREAD_COLOR));
  EXPECT_FALSE(decode_png_fast(hand_made_png(rgb, {.trailing_data = true}), cv::IMREAD_COLOR));
  EXPECT_FALSE(decode_png_fast(hand_made_png(rgb, {.idat_split = 500, .between_idat = "t3Xt"}),
                               cv::IMREAD_COLOR));
  Bytes taller = hand_made_png(rgb.rowRange(0, 39), {});
  taller[23] = 40;  // IHDR's height, 39 -> 40, and the chunk's CRC made good again
  const std::uint32_t crc = libdeflate_crc32(0, &taller[12], 17);
  for (int i = 0; i < 4; ++i) taller[29 + i] = static_cast<unsigned char>(crc >> (24 - 8 * i));
  EXPECT_FALSE(decode_png_fast(taller, cv::IMREAD_COLOR));
}

}  // namespace
}  // namespace minemap::io
