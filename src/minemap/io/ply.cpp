#include "minemap/io/ply.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>

#include "minemap/io/atomic_file.hpp"
#include "minemap/io/binary_buffer.hpp"
#include "minemap/io/coordinate_bounds.hpp"

namespace minemap::io {

namespace fs = std::filesystem;

std::vector<unsigned char> read_file_bytes(const fs::path& file) {
  if (!fs::exists(file)) throw InputError(at_file(file, "file not found"));
  if (fs::is_directory(file)) throw InputError(at_file(file, "is a folder, not a file"));
  std::ifstream stream(file, std::ios::binary);
  if (!stream) throw InputError(at_file(file, "cannot open"));
  return {std::istreambuf_iterator<char>(stream), std::istreambuf_iterator<char>()};
}

namespace {

struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  std::optional<ScalarType> list_count_type;  // set for "property list"
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  bool ascii = false;
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;
};

ScalarType parse_ply_type(const std::string& name, const fs::path& file, std::size_t line) {
  if (name == "char" || name == "int8") return ScalarType::kInt8;
  if (name == "uchar" || name == "uint8") return ScalarType::kUint8;
  if (name == "short" || name == "int16") return ScalarType::kInt16;
  if (name == "ushort" || name == "uint16") return ScalarType::kUint16;
  if (name == "int" || name == "int32") return ScalarType::kInt32;
  if (name == "uint" || name == "uint32") return ScalarType::kUint32;
  if (name == "float" || name == "float32") return ScalarType::kFloat32;
  if (name == "double" || name == "float64") return ScalarType::kFloat64;
  throw InputError(at_line(file, line, "unknown PLY property type '" + name + "'"));
}

PlyHeader parse_ply_header(const std::vector<unsigned char>& bytes, const fs::path& file) {
  const std::string text(bytes.begin(), bytes.begin() + std::min<std::size_t>(bytes.size(), 65536));
  const std::size_t end = text.find("end_header");
  if (text.rfind("ply", 0) != 0) throw InputError(at_file(file, "not a PLY file (no 'ply' magic)"));
  if (end == std::string::npos) throw InputError(at_file(file, "PLY header has no end_header"));
  PlyHeader header;
  header.body_offset = text.find('\n', end);
  if (header.body_offset == std::string::npos)
    throw InputError(at_file(file, "PLY header is truncated"));
  ++header.body_offset;
  std::istringstream lines(text.substr(0, end));
  std::string line;
  std::size_t number = 0;
  bool have_format = false;
  while (std::getline(lines, line)) {
    ++number;
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "format") {
      std::string format;
      words >> format;
      if (format == "ascii")
        header.ascii = true;
      else if (format == "binary_little_endian")
        header.ascii = false;
      else
        throw InputError(at_line(file, number, "unsupported PLY format '" + format + "'"));
      have_format = true;
    } else if (keyword == "element") {
      PlyElement element;
      long long count = -1;
      words >> element.name >> count;
      if (!words || count < 0) throw InputError(at_line(file, number, "malformed element line"));
      element.count = static_cast<std::size_t>(count);
      header.elements.push_back(element);
    } else if (keyword == "property") {
      if (header.elements.empty())
        throw InputError(at_line(file, number, "property before element"));
      std::string type;
      words >> type;
      PlyProperty property;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type;
        property.list_count_type = parse_ply_type(count_type, file, number);
        property.type = parse_ply_type(item_type, file, number);
      } else {
        property.type = parse_ply_type(type, file, number);
      }
      words >> property.name;
      if (!words) throw InputError(at_line(file, number, "malformed property line"));
      header.elements.back().properties.push_back(property);
    }
  }
  if (!have_format) throw InputError(at_file(file, "PLY header has no format line"));
  return header;
}

// Column of each attribute we read inside the vertex record; -1 when absent.
struct VertexLayout {
  int x = -1, y = -1, z = -1, red = -1, green = -1, blue = -1, nx = -1, ny = -1, nz = -1;
  static VertexLayout of(const PlyElement& vertex) {
    VertexLayout layout;
    for (int i = 0; i < static_cast<int>(vertex.properties.size()); ++i) {
      const std::string& n = vertex.properties[i].name;
      int* slot = n == "x"                   ? &layout.x
                  : n == "y"                 ? &layout.y
                  : n == "z"                 ? &layout.z
                  : n == "red" || n == "r"   ? &layout.red
                  : n == "green" || n == "g" ? &layout.green
                  : n == "blue" || n == "b"  ? &layout.blue
                  : n == "nx"                ? &layout.nx
                  : n == "ny"                ? &layout.ny
                  : n == "nz"                ? &layout.nz
                                             : nullptr;
      if (slot) *slot = i;
    }
    return layout;
  }
  [[nodiscard]] bool has_colors() const { return red >= 0 && green >= 0 && blue >= 0; }
  [[nodiscard]] bool has_normals() const { return nx >= 0 && ny >= 0 && nz >= 0; }
};

// A colour value as a byte; refuses one outside [0, 255] (or not a number).
std::uint8_t colour_channel(double value, const fs::path& file, std::size_t index) {
  if (!(value >= 0.0 && value <= 255.0)) {
    throw InputError(at_file(file, "vertex " + std::to_string(index) + ": colour value " +
                                       std::to_string(value) + " is outside [0, 255]"));
  }
  return static_cast<std::uint8_t>(value);
}

// A list's length as read from the file: a whole number no larger than `limit`.
std::size_t list_length(double count, std::size_t limit, const std::string& element,
                        const fs::path& file) {
  if (!(count >= 0.0 && count <= static_cast<double>(limit)) || count != std::floor(count)) {
    throw InputError(at_file(file, element + ": list length " + std::to_string(count) +
                                       " is negative, fractional or beyond the file"));
  }
  return static_cast<std::size_t>(count);
}

// Refuses a vertex whose position is not finite or beyond kMaxCoordinateM.
void store_vertex(const std::vector<double>& values, const VertexLayout& layout, PointCloud& cloud,
                  const fs::path& file, std::size_t index) {
  for (const auto& [column, name] : {std::pair{layout.x, "x"}, {layout.y, "y"}, {layout.z, "z"}}) {
    if (!usable_coordinate(values[column])) {
      throw coordinate_error(values[column], file.string() + ": vertex " + std::to_string(index),
                             name);
    }
  }
  cloud.points.emplace_back(values[layout.x], values[layout.y], values[layout.z]);
  if (layout.has_colors()) {
    cloud.colors.push_back({colour_channel(values[layout.red], file, index),
                            colour_channel(values[layout.green], file, index),
                            colour_channel(values[layout.blue], file, index)});
  }
  if (layout.has_normals()) {
    cloud.normals.emplace_back(values[layout.nx], values[layout.ny], values[layout.nz]);
  }
}

// Reads (or skips, when out is null) one element's records from a binary body.
void read_binary_element(ByteCursor& cursor, const PlyElement& element, PointCloud* out,
                         const fs::path& file) {
  if (element.properties.empty()) return;  // records of nothing: no bytes to read
  const VertexLayout layout = VertexLayout::of(element);
  std::vector<double> values(element.properties.size(), 0.0);
  for (std::size_t r = 0; r < element.count; ++r) {
    for (std::size_t p = 0; p < element.properties.size(); ++p) {
      const PlyProperty& property = element.properties[p];
      if (property.list_count_type) {
        const double stored =
            load_scalar(cursor.take(scalar_size(*property.list_count_type), "a list"),
                        *property.list_count_type);
        const std::size_t item = scalar_size(property.type);
        cursor.take(list_length(stored, cursor.remaining() / item, element.name, file) * item,
                    "a list");
        continue;
      }
      values[p] =
          load_scalar(cursor.take(scalar_size(property.type), element.name.c_str()), property.type);
    }
    if (out) store_vertex(values, layout, *out, file, r);
  }
}

void read_ascii_element(std::istringstream& body, const PlyElement& element, PointCloud* out,
                        const fs::path& file) {
  if (element.properties.empty()) return;  // records of nothing: no bytes to read
  const VertexLayout layout = VertexLayout::of(element);
  std::vector<double> values(element.properties.size(), 0.0);
  for (std::size_t r = 0; r < element.count; ++r) {
    for (std::size_t p = 0; p < element.properties.size(); ++p) {
      if (element.properties[p].list_count_type) {
        double count = -1.0;
        body >> count;
        const std::size_t length =
            body ? list_length(count, static_cast<std::size_t>(body.rdbuf()->in_avail()),
                               element.name, file)
                 : 0;
        for (std::size_t i = 0; i < length && body; ++i) body >> values[p];
      } else if (std::string token; body >> token) {
        // from_chars, not >>: it reads "nan" and "inf", which the check then names.
        const auto [end, error] =
            std::from_chars(token.data(), token.data() + token.size(), values[p]);
        if (error != std::errc() || end != token.data() + token.size()) {
          throw InputError(at_file(
              file, element.name + " " + std::to_string(r) + ": '" + token + "' is not a number"));
        }
      }
      if (!body) {
        throw InputError(at_file(file, "PLY data ends or is malformed in " + element.name + " " +
                                           std::to_string(r) + " of " +
                                           std::to_string(element.count)));
      }
    }
    if (out) store_vertex(values, layout, *out, file, r);
  }
}

}  // namespace

PointCloud read_ply(const fs::path& file) {
  const std::vector<unsigned char> bytes = read_file_bytes(file);
  const PlyHeader header = parse_ply_header(bytes, file);
  const PlyElement* vertex = nullptr;
  for (const PlyElement& e : header.elements) {
    if (e.name == "vertex") vertex = &e;
  }
  if (!vertex) throw InputError(at_file(file, "PLY file has no vertex element"));
  const VertexLayout layout = VertexLayout::of(*vertex);
  if (layout.x < 0 || layout.y < 0 || layout.z < 0) {
    throw InputError(at_file(file, "PLY vertex element lacks x, y or z"));
  }
  PointCloud cloud;
  // Every vertex takes at least a byte: a count beyond the file's size is not reserved for.
  cloud.reserve(std::min(vertex->count, bytes.size()), layout.has_colors(), layout.has_normals());
  if (header.ascii) {
    std::istringstream body(
        std::string(bytes.begin() + static_cast<long>(header.body_offset), bytes.end()));
    for (const PlyElement& e : header.elements) {
      read_ascii_element(body, e, &e == vertex ? &cloud : nullptr, file);
      if (&e == vertex) break;
    }
  } else {
    ByteCursor cursor(bytes, header.body_offset, file);
    for (const PlyElement& e : header.elements) {
      read_binary_element(cursor, e, &e == vertex ? &cloud : nullptr, file);
      if (&e == vertex) break;
    }
  }
  return cloud;
}

void write_ply(const fs::path& file, const PointCloud& cloud, PlyFormat format) {
  cloud.validate();
  const bool ascii = format == PlyFormat::kAscii;
  write_atomically(file, [&](std::ostream& out) {
    out << "ply\nformat " << (ascii ? "ascii" : "binary_little_endian") << " 1.0\n"
        << "comment written by minemap\n"
        << "element vertex " << cloud.size() << "\n"
        << "property float x\nproperty float y\nproperty float z\n";
    if (cloud.has_colors())
      out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    if (cloud.has_normals()) out << "property float nx\nproperty float ny\nproperty float nz\n";
    out << "end_header\n";
    if (ascii) {
      char line[256];
      for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3f& p = cloud.points[i];
        int n = std::snprintf(line, sizeof line, "%.9g %.9g %.9g", p.x(), p.y(), p.z());
        if (cloud.has_colors()) {
          n += std::snprintf(line + n, sizeof line - n, " %u %u %u", cloud.colors[i].r,
                             cloud.colors[i].g, cloud.colors[i].b);
        }
        if (cloud.has_normals()) {
          const Eigen::Vector3f& q = cloud.normals[i];
          n += std::snprintf(line + n, sizeof line - n, " %.9g %.9g %.9g", q.x(), q.y(), q.z());
        }
        out << line << '\n';
      }
      return;
    }
    const std::size_t stride = 12 + (cloud.has_colors() ? 3 : 0) + (cloud.has_normals() ? 12 : 0);
    std::vector<char> body(stride * cloud.size());
    char* p = body.data();
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      std::memcpy(p, cloud.points[i].data(), 12);
      p += 12;
      if (cloud.has_colors()) {
        std::memcpy(p, &cloud.colors[i], 3);
        p += 3;
      }
      if (cloud.has_normals()) {
        std::memcpy(p, cloud.normals[i].data(), 12);
        p += 12;
      }
    }
    out.write(body.data(), std::ssize(body));
  });
}

}  // namespace minemap::io
