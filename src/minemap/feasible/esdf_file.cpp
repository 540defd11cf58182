#include "minemap/feasible/esdf_file.hpp"

#include <array>
#include <cstring>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/binary_buffer.hpp"
#include "minemap/occupancy/block_limits.hpp"

namespace minemap::feasible {

namespace {
constexpr char kMagic[8] = {'M', 'N', 'M', 'P', 'E', 'S', 'D', 'F'};
}

void save_distance_field(const std::filesystem::path& file, const DistanceField& field) {
  std::vector<unsigned char> out;
  for (char ch : kMagic) out.push_back(static_cast<unsigned char>(ch));
  io::put(out, kEsdfFileVersion);
  io::put(out, field.resolution());
  io::put(out, field.config().max_distance_m);
  io::put(out, static_cast<std::uint8_t>(field.config().unknown_is_obstacle));
  io::put(out, static_cast<std::uint64_t>(field.block_count()));
  for (std::size_t b = 0; b < field.block_count(); ++b) {
    const VoxelKey& k = field.block_coords(b);
    io::put(out, k.x);
    io::put(out, k.y);
    io::put(out, k.z);
    for (std::uint16_t v : field.block_values(b)) io::put(out, v);
  }
  io::put(out, io::fnv1a(out.data(), out.size()));
  io::write_atomically(file, [&](std::ostream& s) {
    s.write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(out.size()));
  });
}

DistanceField load_distance_field(const std::filesystem::path& file) {
  const std::vector<unsigned char> bytes = io::read_file_bytes(file);
  if (bytes.size() < 8 + 8 || std::memcmp(bytes.data(), kMagic, 8) != 0) {
    throw InputError(at_file(file, "not a minemap distance field (bad magic)"));
  }
  const std::size_t checked = bytes.size() - 8;
  std::uint64_t checksum = 0;
  std::memcpy(&checksum, bytes.data() + checked, 8);
  if (io::fnv1a(bytes.data(), checked) != checksum) {
    throw InputError(at_file(file, "checksum mismatch (truncated or corrupt)"));
  }
  const std::vector<unsigned char> body(bytes.begin(),
                                        bytes.begin() + static_cast<std::ptrdiff_t>(checked));
  io::ByteCursor cursor(body, 8, file);
  const auto version = io::get<std::uint32_t>(cursor, "version");
  if (version != kEsdfFileVersion) {
    throw InputError(at_file(file, "distance field version " + std::to_string(version) +
                                       ", this build reads " + std::to_string(kEsdfFileVersion)));
  }
  const auto resolution = io::get<double>(cursor, "resolution");
  DistanceFieldConfig config;
  config.max_distance_m = io::get<double>(cursor, "max distance");
  config.unknown_is_obstacle = io::get<std::uint8_t>(cursor, "unknown rule") != 0;
  if (!(resolution > 0.0) || resolution > 10.0) {
    throw InputError(at_file(file, "resolution " + std::to_string(resolution) + " out of range"));
  }
  try {
    config.validate(resolution);
  } catch (const InputError& e) {
    throw InputError(at_file(file, e.what()));
  }
  DistanceField field(resolution, config);
  const auto blocks = io::get<std::uint64_t>(cursor, "block count");
  if (blocks > cursor.remaining() / (12 + 1024)) {
    throw InputError(at_file(file, "block count " + std::to_string(blocks) + " exceeds the file"));
  }
  std::array<std::uint16_t, 512> values{};
  for (std::uint64_t b = 0; b < blocks; ++b) {
    VoxelKey k;
    k.x = io::get<std::int32_t>(cursor, "block");
    k.y = io::get<std::int32_t>(cursor, "block");
    k.z = io::get<std::int32_t>(cursor, "block");
    if (!occupancy::storable_block(k)) {
      throw InputError(at_file(
          file, "block " + std::to_string(b) + " lies beyond +-2^20 blocks (corrupt coordinates)"));
    }
    const unsigned char* raw = cursor.take(sizeof values, "block values");
    std::memcpy(values.data(), raw, sizeof values);
    field.set_block(k, values);
  }
  if (cursor.remaining() != 0) throw InputError(at_file(file, "trailing bytes after the blocks"));
  return field;
}

}  // namespace minemap::feasible
