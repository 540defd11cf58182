#include "minemap/occupancy/map_file.hpp"

#include <cstring>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/binary_buffer.hpp"
#include "minemap/io/lzf.hpp"
#include "minemap/occupancy/block_limits.hpp"

namespace minemap::occupancy {

namespace {

constexpr char kMagic[8] = {'M', 'N', 'M', 'P', 'O', 'C', 'C', '\0'};
enum ChildKind : std::uint8_t { kUniformChild = 0, kFloatChild = 1, kTernaryChild = 2 };

using io::fnv1a;
using io::get;
using io::put;

// 0 unknown, 1 clamp_min, 2 clamp_max; -1 for any other value.
int ternary_code(float v, const LogOddsModel& m) {
  if (!is_known(v)) return 0;
  if (v == m.min) return 1;
  if (v == m.max) return 2;
  return -1;
}

void encode_child(std::vector<unsigned char>& out, const float* values, const LogOddsModel& m,
                  ChildKind kind) {
  if (kind == kFloatChild) {
    const auto* p = reinterpret_cast<const unsigned char*>(values);
    out.insert(out.end(), p, p + kChildVoxels * sizeof(float));
    return;
  }
  for (int byte = 0; byte < kChildVoxels / 4; ++byte) {
    unsigned char packed = 0;
    for (int j = 0; j < 4; ++j)
      packed |= static_cast<unsigned char>(ternary_code(values[byte * 4 + j], m) << (2 * j));
    out.push_back(packed);
  }
}

std::vector<unsigned char> encode_blocks(const OccupancyMap& map) {
  std::vector<unsigned char> out;
  const LogOddsModel& m = map.model();
  for (std::size_t i = 0; i < map.block_count(); ++i) {
    const BlockData b = map.block(i);
    put(out, b.block.x);
    put(out, b.block.y);
    put(out, b.block.z);
    std::array<ChildKind, kBlockChildren> kinds{};
    std::uint16_t packed_kinds = 0;
    for (int c = 0; c < kBlockChildren; ++c) {
      if (b.dense[c]) {
        bool ternary = true;
        for (int v = 0; v < kChildVoxels && ternary; ++v)
          ternary = ternary_code(b.dense[c][v], m) >= 0;
        kinds[c] = ternary ? kTernaryChild : kFloatChild;
      }
      packed_kinds |= static_cast<std::uint16_t>(kinds[c] << (2 * c));
    }
    put(out, packed_kinds);
    for (int c = 0; c < kBlockChildren; ++c) {
      if (kinds[c] == kUniformChild) {
        put(out, b.uniform[c]);
      } else {
        encode_child(out, b.dense[c], m, kinds[c]);
      }
    }
  }
  return out;
}

void decode_blocks(const std::vector<unsigned char>& payload, std::uint64_t count,
                   const std::filesystem::path& file, OccupancyMap& map) {
  io::ByteCursor cursor(payload, 0, file);
  const LogOddsModel& m = map.model();
  const float from_code[3] = {kUnknownLogOdds, m.min, m.max};
  std::array<std::array<float, kChildVoxels>, kBlockChildren> storage{};
  for (std::uint64_t i = 0; i < count; ++i) {
    BlockData b;
    b.block.x = get<std::int32_t>(cursor, "block coordinates");
    b.block.y = get<std::int32_t>(cursor, "block coordinates");
    b.block.z = get<std::int32_t>(cursor, "block coordinates");
    if (!storable_block(b.block)) {
      throw InputError(at_file(
          file, "block " + std::to_string(i) + " lies beyond +-2^20 blocks (corrupt coordinates)"));
    }
    const auto kinds = get<std::uint16_t>(cursor, "child kinds");
    for (int c = 0; c < kBlockChildren; ++c) {
      const int kind = (kinds >> (2 * c)) & 3;
      if (kind == kUniformChild) {
        b.uniform[c] = get<float>(cursor, "uniform child");
      } else if (kind == kFloatChild) {
        std::memcpy(storage[c].data(), cursor.take(kChildVoxels * sizeof(float), "dense child"),
                    kChildVoxels * sizeof(float));
        b.dense[c] = storage[c].data();
      } else if (kind == kTernaryChild) {
        const unsigned char* p = cursor.take(kChildVoxels / 4, "max-likelihood child");
        for (int v = 0; v < kChildVoxels; ++v) {
          const int code = (p[v / 4] >> (2 * (v % 4))) & 3;
          if (code == 3)
            throw InputError(
                at_file(file, "corrupt max-likelihood child in block " + std::to_string(i)));
          storage[c][v] = from_code[code];
        }
        b.dense[c] = storage[c].data();
      } else {
        throw InputError(at_file(file, "unknown child kind in block " + std::to_string(i)));
      }
    }
    map.set_block(b);
  }
  if (cursor.remaining() != 0)
    throw InputError(at_file(file, "trailing bytes after the last block"));
}

}  // namespace

std::vector<unsigned char> encode_map(const OccupancyMap& map) {
  std::vector<unsigned char> out;
  for (char ch : kMagic) out.push_back(static_cast<unsigned char>(ch));
  put(out, kMapFileVersion);
  const OccupancyConfig& c = map.config();
  for (double v : {c.resolution_m, c.prob_hit, c.prob_miss, c.clamp_min, c.clamp_max,
                   c.free_threshold, c.occupied_threshold, c.max_range_m}) {
    put(out, v);
  }
  const std::vector<unsigned char> payload = encode_blocks(map);
  const std::vector<unsigned char> compressed = io::lzf_compress(payload);
  put(out, static_cast<std::uint64_t>(map.block_count()));
  put(out, static_cast<std::uint64_t>(payload.size()));
  put(out, static_cast<std::uint64_t>(compressed.size()));
  out.insert(out.end(), compressed.begin(), compressed.end());
  put(out, fnv1a(out.data(), out.size()));
  return out;
}

OccupancyMap decode_map(const std::vector<unsigned char>& bytes,
                        const std::filesystem::path& file) {
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    throw InputError(
        at_file(file, "not a minemap map file (bad magic; OctoMap files end in .bt or .ot)"));
  }
  io::ByteCursor cursor(bytes, sizeof(kMagic), file);
  const auto version = get<std::uint32_t>(cursor, "version");
  if (version != kMapFileVersion) {
    throw InputError(at_file(file, "map file version " + std::to_string(version) +
                                       " is not supported (expected " +
                                       std::to_string(kMapFileVersion) + ")"));
  }
  OccupancyConfig c;
  for (double* v : {&c.resolution_m, &c.prob_hit, &c.prob_miss, &c.clamp_min, &c.clamp_max,
                    &c.free_threshold, &c.occupied_threshold, &c.max_range_m}) {
    *v = get<double>(cursor, "header");
  }
  const auto blocks = get<std::uint64_t>(cursor, "header");
  const auto payload_size = get<std::uint64_t>(cursor, "header");
  const auto compressed_size = get<std::uint64_t>(cursor, "header");
  const unsigned char* compressed = cursor.take(compressed_size, "compressed blocks");
  const std::size_t checked = cursor.offset();
  const auto checksum = get<std::uint64_t>(cursor, "checksum");
  if (cursor.remaining() != 0) throw InputError(at_file(file, "trailing bytes after the checksum"));
  if (fnv1a(bytes.data(), checked) != checksum)
    throw InputError(at_file(file, "checksum mismatch: the file is corrupt"));
  try {
    c.validate();
  } catch (const InputError& e) {
    throw InputError(at_file(file, e.what()));
  }
  OccupancyMap map(c);
  std::vector<unsigned char> payload;
  try {
    payload = io::lzf_decompress({compressed, compressed_size}, payload_size);
  } catch (const InputError& e) {
    throw InputError(at_file(file, std::string("block data: ") + e.what()));
  }
  decode_blocks(payload, blocks, file, map);
  return map;
}

void save_map(const std::filesystem::path& file, const OccupancyMap& map) {
  const std::vector<unsigned char> bytes = encode_map(map);
  io::write_atomically(file, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  });
}

OccupancyMap load_map(const std::filesystem::path& file) {
  return decode_map(io::read_file_bytes(file), file);
}

}  // namespace minemap::occupancy
