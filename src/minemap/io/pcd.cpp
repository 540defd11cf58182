#include "minemap/io/pcd.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>
#include <string_view>

#include "minemap/io/atomic_file.hpp"
#include "minemap/io/binary_buffer.hpp"
#include "minemap/io/coordinate_bounds.hpp"
#include "minemap/io/lzf.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

namespace {

struct PcdField {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  std::size_t count = 1;
  std::size_t offset = 0;  // byte offset inside one point record
  [[nodiscard]] std::size_t bytes() const { return scalar_size(type) * count; }
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::size_t points = 0;
  std::size_t record_bytes = 0;
  std::string data;
  std::size_t body_offset = 0;
  [[nodiscard]] int index_of(std::string_view name) const {
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (fields[i].name == name) return static_cast<int>(i);
    }
    return -1;
  }
};

ScalarType pcd_type(char type, std::size_t size, const fs::path& file) {
  const std::string key = std::string(1, type) + std::to_string(size);
  if (key == "I1") return ScalarType::kInt8;
  if (key == "U1") return ScalarType::kUint8;
  if (key == "I2") return ScalarType::kInt16;
  if (key == "U2") return ScalarType::kUint16;
  if (key == "I4") return ScalarType::kInt32;
  if (key == "U4") return ScalarType::kUint32;
  if (key == "F4") return ScalarType::kFloat32;
  if (key == "F8") return ScalarType::kFloat64;
  throw InputError(at_file(file, "unsupported PCD field type " + key));
}

std::vector<std::string> words_of(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> words;
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

std::size_t to_size(const std::string& text, const fs::path& file, std::size_t line) {
  std::size_t value = 0;
  const auto [ptr, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || ptr != text.data() + text.size()) {
    throw InputError(at_line(file, line, "'" + text + "' is not a count"));
  }
  return value;
}

PcdHeader parse_pcd_header(const std::vector<unsigned char>& bytes, const fs::path& file) {
  PcdHeader header;
  std::vector<std::string> sizes, types, counts;
  std::size_t width = 0, height = 1, line_number = 0, pos = 0;
  bool have_points = false;
  while (header.data.empty()) {
    const auto begin = bytes.begin() + static_cast<long>(pos);
    const auto end = std::find(begin, bytes.end(), static_cast<unsigned char>('\n'));
    if (end == bytes.end()) throw InputError(at_file(file, "PCD header has no DATA line"));
    const std::string line(begin, end);
    pos = static_cast<std::size_t>(end - bytes.begin()) + 1;
    ++line_number;
    const std::vector<std::string> w = words_of(line);
    if (w.empty() || w[0][0] == '#') continue;
    const std::vector<std::string> values(w.begin() + 1, w.end());
    if (w[0] == "FIELDS") {
      for (const std::string& name : values) header.fields.push_back({name});
    } else if (w[0] == "SIZE")
      sizes = values;
    else if (w[0] == "TYPE")
      types = values;
    else if (w[0] == "COUNT")
      counts = values;
    else if (w[0] == "WIDTH" && !values.empty())
      width = to_size(values[0], file, line_number);
    else if (w[0] == "HEIGHT" && !values.empty())
      height = to_size(values[0], file, line_number);
    else if (w[0] == "POINTS" && !values.empty()) {
      header.points = to_size(values[0], file, line_number);
      have_points = true;
    } else if (w[0] == "DATA" && !values.empty())
      header.data = values[0];
    else if (w[0] != "VERSION" && w[0] != "VIEWPOINT") {
      throw InputError(at_line(file, line_number, "unknown PCD header line '" + w[0] + "'"));
    }
  }
  header.body_offset = pos;
  if (!have_points) header.points = width * height;
  if (header.fields.empty() || sizes.size() != header.fields.size() ||
      types.size() != header.fields.size() ||
      (!counts.empty() && counts.size() != header.fields.size())) {
    throw InputError(at_file(file, "PCD header FIELDS, SIZE, TYPE and COUNT disagree in length"));
  }
  for (std::size_t i = 0; i < header.fields.size(); ++i) {
    PcdField& f = header.fields[i];
    if (types[i].size() != 1) throw InputError(at_file(file, "bad PCD TYPE '" + types[i] + "'"));
    f.type = pcd_type(types[i][0], to_size(sizes[i], file, 0), file);
    f.count = counts.empty() ? 1 : to_size(counts[i], file, 0);
    if (f.count == 0 || f.count > 65536) {
      throw InputError(at_file(file, "PCD field '" + f.name + "' has COUNT " +
                                         std::to_string(f.count) + " (1 to 65536 accepted)"));
    }
    if ((f.name == "rgb" || f.name == "rgba") && f.bytes() < 4) {
      throw InputError(at_file(file, "PCD field '" + f.name + "' has " + std::to_string(f.bytes()) +
                                         " bytes (4 expected)"));
    }
    f.offset = header.record_bytes;
    header.record_bytes += f.bytes();
  }
  if (header.data != "ascii" && header.data != "binary" && header.data != "binary_compressed") {
    throw InputError(at_file(file, "unsupported PCD DATA '" + header.data + "'"));
  }
  return header;
}

// Reads point r's values for the requested fields from raw bytes (binary or
// decompressed field-major storage) into the cloud.
struct FieldSlots {
  int x, y, z, rgb, nx, ny, nz;
  static FieldSlots of(const PcdHeader& h) {
    int rgb = h.index_of("rgb");
    if (rgb < 0) rgb = h.index_of("rgba");
    return {h.index_of("x"),        h.index_of("y"),        h.index_of("z"),       rgb,
            h.index_of("normal_x"), h.index_of("normal_y"), h.index_of("normal_z")};
  }
  [[nodiscard]] bool has_normals() const { return nx >= 0 && ny >= 0 && nz >= 0; }
};

// A non-finite point is PCD's "no return" (organized clouds) and is dropped; a finite one
// beyond kMaxCoordinateM is corrupt and refused.
void add_point(const double value[7], std::uint32_t rgb_bits, const FieldSlots& slots,
               PointCloud& cloud, const fs::path& file, std::size_t index) {
  if (!std::isfinite(value[0]) || !std::isfinite(value[1]) || !std::isfinite(value[2])) return;
  static constexpr const char* kAxes[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    if (!usable_coordinate(value[k])) {
      throw coordinate_error(value[k], file.string() + ": point " + std::to_string(index),
                             kAxes[k]);
    }
  }
  cloud.points.emplace_back(value[0], value[1], value[2]);
  if (slots.rgb >= 0) {
    cloud.colors.push_back({static_cast<std::uint8_t>(rgb_bits >> 16 & 0xff),
                            static_cast<std::uint8_t>(rgb_bits >> 8 & 0xff),
                            static_cast<std::uint8_t>(rgb_bits & 0xff)});
  }
  if (slots.has_normals()) cloud.normals.emplace_back(value[4], value[5], value[6]);
}

void read_binary_body(const PcdHeader& h, const unsigned char* base, bool field_major,
                      PointCloud& cloud, const fs::path& file) {
  const FieldSlots slots = FieldSlots::of(h);
  const int wanted[7] = {slots.x, slots.y, slots.z, -1, slots.nx, slots.ny, slots.nz};
  for (std::size_t r = 0; r < h.points; ++r) {
    auto at = [&](int f) {
      const PcdField& field = h.fields[static_cast<std::size_t>(f)];
      return field_major ? base + field.offset * h.points + r * field.bytes()
                         : base + r * h.record_bytes + field.offset;
    };
    double value[7] = {};
    for (int k = 0; k < 7; ++k) {
      if (wanted[k] >= 0)
        value[k] = load_scalar(at(wanted[k]), h.fields[static_cast<std::size_t>(wanted[k])].type);
    }
    std::uint32_t rgb_bits = 0;
    if (slots.rgb >= 0) std::memcpy(&rgb_bits, at(slots.rgb), 4);
    add_point(value, rgb_bits, slots, cloud, file, r);
  }
}

void read_ascii_body(const PcdHeader& h, const std::vector<unsigned char>& bytes,
                     const fs::path& file, PointCloud& cloud) {
  const FieldSlots slots = FieldSlots::of(h);
  std::istringstream body(
      std::string(bytes.begin() + static_cast<long>(h.body_offset), bytes.end()));
  std::string token;
  for (std::size_t r = 0; r < h.points; ++r) {
    double value[7] = {};
    std::uint32_t rgb_bits = 0;
    for (std::size_t f = 0; f < h.fields.size(); ++f) {
      for (std::size_t c = 0; c < h.fields[f].count; ++c) {
        if (!(body >> token)) {
          throw InputError(at_file(file, "PCD data ends after " + std::to_string(r) + " of " +
                                             std::to_string(h.points) + " points"));
        }
        const int fi = static_cast<int>(f);
        double v = token == "nan" || token == "NaN" ? NAN : std::strtod(token.c_str(), nullptr);
        if (fi == slots.rgb) {
          if (h.fields[f].type == ScalarType::kFloat32) {
            const float as_float = static_cast<float>(v);
            std::memcpy(&rgb_bits, &as_float, 4);
          } else if (v >= 0.0 && v <= 4294967295.0) {
            rgb_bits = static_cast<std::uint32_t>(v);
          } else {
            throw InputError(at_file(file, "point " + std::to_string(r) + ": rgb value '" + token +
                                               "' is not a 32-bit colour"));
          }
        }
        const int slot_of[7] = {slots.x, slots.y, slots.z, -1, slots.nx, slots.ny, slots.nz};
        for (int k = 0; k < 7; ++k) {
          if (slot_of[k] == fi && c == 0) value[k] = v;
        }
      }
    }
    add_point(value, rgb_bits, slots, cloud, file, r);
  }
}

}  // namespace

PointCloud read_pcd(const fs::path& file) {
  const std::vector<unsigned char> bytes = read_file_bytes(file);
  const PcdHeader h = parse_pcd_header(bytes, file);
  const FieldSlots slots = FieldSlots::of(h);
  if (slots.x < 0 || slots.y < 0 || slots.z < 0) {
    throw InputError(at_file(file, "PCD file lacks an x, y or z field"));
  }
  // Every point takes at least a byte (ascii) or a record: POINTS beyond that is not reserved.
  PointCloud cloud;
  cloud.reserve(std::min(h.points, bytes.size()), slots.rgb >= 0, slots.has_normals());
  if (h.data == "ascii") {
    read_ascii_body(h, bytes, file, cloud);
    return cloud;
  }
  if (h.points > std::numeric_limits<std::size_t>::max() / h.record_bytes) {
    throw InputError(at_file(file, "PCD POINTS " + std::to_string(h.points) + " x " +
                                       std::to_string(h.record_bytes) + " bytes overflows"));
  }
  if (h.data == "binary") {
    ByteCursor cursor(bytes, h.body_offset, file);
    read_binary_body(h, cursor.take(h.points * h.record_bytes, "PCD points"), false, cloud, file);
  } else {
    ByteCursor cursor(bytes, h.body_offset, file);
    std::uint32_t sizes[2];
    std::memcpy(sizes, cursor.take(8, "PCD compressed sizes"), 8);
    if (sizes[1] != h.points * h.record_bytes) {
      throw InputError(at_file(file, "PCD uncompressed size " + std::to_string(sizes[1]) +
                                         " does not match POINTS x record size"));
    }
    const unsigned char* compressed = cursor.take(sizes[0], "PCD compressed data");
    std::vector<unsigned char> raw;
    try {
      raw = lzf_decompress({compressed, sizes[0]}, sizes[1]);
    } catch (const InputError& e) {
      throw InputError(at_file(file, e.what()));
    }
    read_binary_body(h, raw.data(), true, cloud, file);
  }
  return cloud;
}

void write_pcd(const fs::path& file, const PointCloud& cloud, PcdFormat format) {
  cloud.validate();
  const bool colors = cloud.has_colors(), normals = cloud.has_normals();
  const std::size_t n = cloud.size();
  const std::size_t floats_per_point = 3 + (colors ? 1 : 0) + (normals ? 3 : 0);
  // Field-major values: x..., y..., z..., [rgb...], [nx..., ny..., nz...]
  std::vector<float> columns(floats_per_point * n);
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t c = 0;
    for (int k = 0; k < 3; ++k) columns[c++ * n + i] = cloud.points[i][k];
    if (colors) {
      const std::uint32_t bits = std::uint32_t{cloud.colors[i].r} << 16 |
                                 std::uint32_t{cloud.colors[i].g} << 8 | cloud.colors[i].b;
      std::memcpy(&columns[c++ * n + i], &bits, 4);
    }
    if (normals) {
      for (int k = 0; k < 3; ++k) columns[c++ * n + i] = cloud.normals[i][k];
    }
  }
  const char* data = format == PcdFormat::kAscii    ? "ascii"
                     : format == PcdFormat::kBinary ? "binary"
                                                    : "binary_compressed";
  write_atomically(file, [&](std::ostream& out) {
    std::string fields = "x y z", sizes = "4 4 4", types = "F F F", counts = "1 1 1";
    if (colors) fields += " rgb", sizes += " 4", types += " F", counts += " 1";
    if (normals) {
      fields += " normal_x normal_y normal_z", sizes += " 4 4 4", types += " F F F",
          counts += " 1 1 1";
    }
    out << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " << fields << "\nSIZE "
        << sizes << "\nTYPE " << types << "\nCOUNT " << counts << "\nWIDTH " << n
        << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA " << data << "\n";
    if (format == PcdFormat::kAscii) {
      char buffer[32];
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t c = 0; c < floats_per_point; ++c) {
          std::snprintf(buffer, sizeof buffer, c ? " %.9g" : "%.9g", columns[c * n + i]);
          out << buffer;
        }
        out << '\n';
      }
      return;
    }
    if (format == PcdFormat::kBinary) {
      std::vector<float> rows(columns.size());
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t c = 0; c < floats_per_point; ++c)
          rows[i * floats_per_point + c] = columns[c * n + i];
      }
      out.write(reinterpret_cast<const char*>(rows.data()), std::ssize(rows) * 4);
      return;
    }
    const std::span<const unsigned char> raw(reinterpret_cast<const unsigned char*>(columns.data()),
                                             columns.size() * 4);
    const std::vector<unsigned char> compressed = lzf_compress(raw);
    const std::uint32_t sizes_out[2] = {static_cast<std::uint32_t>(compressed.size()),
                                        static_cast<std::uint32_t>(raw.size())};
    out.write(reinterpret_cast<const char*>(sizes_out), 8);
    out.write(reinterpret_cast<const char*>(compressed.data()), std::ssize(compressed));
  });
}

}  // namespace minemap::io
