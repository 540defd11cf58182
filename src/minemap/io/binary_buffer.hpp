#pragma once
// Bounds-checked little-endian reading of a file held in memory (PLY and PCD bodies).

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "minemap/core/error.hpp"

namespace minemap::io {

// Scalar types shared by PLY and PCD headers.
enum class ScalarType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

inline std::size_t scalar_size(ScalarType type) {
  switch (type) {
    case ScalarType::kInt8:
    case ScalarType::kUint8:
      return 1;
    case ScalarType::kInt16:
    case ScalarType::kUint16:
      return 2;
    case ScalarType::kInt32:
    case ScalarType::kUint32:
    case ScalarType::kFloat32:
      return 4;
    case ScalarType::kFloat64:
      return 8;
  }
  return 0;
}

// Reads a little-endian scalar of the given type at p as a double.
inline double load_scalar(const unsigned char* p, ScalarType type) {
  switch (type) {
    case ScalarType::kInt8:
      return static_cast<std::int8_t>(*p);
    case ScalarType::kUint8:
      return *p;
    case ScalarType::kInt16: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case ScalarType::kUint16: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case ScalarType::kInt32: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case ScalarType::kUint32: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case ScalarType::kFloat32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case ScalarType::kFloat64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
  }
  return 0.0;
}

// Whole file in memory; throws InputError if missing or unreadable.
std::vector<unsigned char> read_file_bytes(const std::filesystem::path& file);

class ByteCursor {
 public:
  ByteCursor(const std::vector<unsigned char>& bytes, std::size_t offset,
             const std::filesystem::path& file)
      : bytes_(bytes), offset_(offset), file_(file) {}
  // Pointer to the next n bytes, advancing past them; throws if the file ends first.
  const unsigned char* take(std::size_t n, const char* what) {
    if (n > bytes_.size() - offset_) {
      throw InputError(
          at_file(file_, std::string("file ends early (truncated?) while reading ") + what));
    }
    const unsigned char* p = bytes_.data() + offset_;
    offset_ += n;
    return p;
  }
  [[nodiscard]] std::size_t offset() const { return offset_; }
  [[nodiscard]] std::size_t remaining() const { return bytes_.size() - offset_; }

 private:
  const std::vector<unsigned char>& bytes_;
  std::size_t offset_;
  const std::filesystem::path& file_;
};

// FNV-1a, 64 bits: the checksum of minemap's own binary files.
inline std::uint64_t fnv1a(const unsigned char* data, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= data[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

// Appends a scalar's bytes (little-endian machines only, as every file here assumes).
template <class T>
void put(std::vector<unsigned char>& out, const T& value) {
  const auto* p = reinterpret_cast<const unsigned char*>(&value);
  out.insert(out.end(), p, p + sizeof(T));
}

template <class T>
T get(ByteCursor& cursor, const char* what) {
  T value;
  std::memcpy(&value, cursor.take(sizeof(T), what), sizeof(T));
  return value;
}

}  // namespace minemap::io
