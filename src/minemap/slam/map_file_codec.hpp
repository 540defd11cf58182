#pragma once
// The payload of the SLAM map file (map_file.hpp), field by field: little-endian writing and
// bounds-checked reading, and the checks a decoded state must pass before anything uses it.
// Internal to map_file.cpp and its tests.

#include <bit>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "minemap/slam/map_file.hpp"

namespace minemap::slam {

class ByteWriter {
 public:
  void u8(std::uint8_t v) { bytes_.push_back(v); }
  void u32(std::uint32_t v) { little_endian(v, 4); }
  void u64(std::uint64_t v) { little_endian(v, 8); }
  void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
  void i64(std::int64_t v) { u64(static_cast<std::uint64_t>(v)); }
  void f32(float v) { u32(std::bit_cast<std::uint32_t>(v)); }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void flag(bool v) { u8(v ? 1 : 0); }
  void count(std::size_t n) { u64(n); }
  [[nodiscard]] std::vector<unsigned char> take() { return std::move(bytes_); }

 private:
  void little_endian(std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) bytes_.push_back(static_cast<unsigned char>(v >> (8 * i)));
  }
  std::vector<unsigned char> bytes_;
};

// Reads the payload; every failure is an InputError "<file>: <what> (payload byte N)".
class ByteReader {
 public:
  ByteReader(const unsigned char* data, std::size_t size, const std::filesystem::path& file)
      : data_(data), size_(size), file_(file) {}
  [[noreturn]] void fail(const std::string& what) const;
  std::uint8_t u8(const char* what) { return static_cast<std::uint8_t>(little_endian(1, what)); }
  std::uint32_t u32(const char* what) { return static_cast<std::uint32_t>(little_endian(4, what)); }
  std::uint64_t u64(const char* what) { return little_endian(8, what); }
  std::int32_t i32(const char* what) { return static_cast<std::int32_t>(u32(what)); }
  std::int64_t i64(const char* what) { return static_cast<std::int64_t>(u64(what)); }
  // Non-finite numbers are refused: no field of a map holds one.
  float f32(const char* what);
  double f64(const char* what);
  bool flag(const char* what);
  // A count of elements of at least min_bytes_each bytes each, refused when the rest of the
  // payload cannot hold that many (a lying count never allocates).
  std::size_t count(std::size_t min_bytes_each, const char* what);
  // A 4-byte section tag, refused when it is not the expected one.
  void section(const char (&tag)[5]);
  [[nodiscard]] std::size_t remaining() const { return size_ - offset_; }

 private:
  std::uint64_t little_endian(int bytes, const char* what);
  const unsigned char* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
  const std::filesystem::path& file_;
};

void write_payload(ByteWriter& out, const SlamState& state);
[[nodiscard]] SlamState read_payload(ByteReader& in);
// The keyframe index's section alone (a vocabulary file holds one with no vectors).
void write_index(ByteWriter& out, const KeyframeIndex::State& index);
[[nodiscard]] KeyframeIndex::State read_index(ByteReader& in);

// Ids that resolve, counts that agree, a spanning tree without cycles, a vocabulary tree that
// ends: what the rest of the SLAM takes for granted. Throws InputError naming the file.
void check_state(const SlamState& state, const std::filesystem::path& file);
// The index's vocabulary tree and idf (and vectors, which must be none in a vocabulary file).
void check_index(const KeyframeIndex::State& index, const std::filesystem::path& file);

}  // namespace minemap::slam
