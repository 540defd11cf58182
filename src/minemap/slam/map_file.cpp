#include "minemap/slam/map_file.hpp"

#include <array>
#include <cstring>
#include <sstream>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/binary_buffer.hpp"
#include "minemap/slam/map_file_codec.hpp"

namespace minemap::slam {

namespace {

constexpr std::array<unsigned char, 8> kMagic = {'M', 'M', 'S', 'L', 'A', 'M', '\r', '\n'};
constexpr std::size_t kHeaderSize = kMagic.size() + 4 + 8;
constexpr std::size_t kChecksumSize = 4;

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t byte = 0; byte < 256; ++byte) {
    std::uint32_t c = byte;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[byte] = c;
  }
  return table;
}

constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

std::uint64_t read_le(const unsigned char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

}  // namespace

std::uint32_t crc32(const unsigned char* data, std::size_t size) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) c = kCrcTable[(c ^ data[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

namespace {

struct FileKind {
  std::array<unsigned char, 8> magic;
  std::uint32_t version;
  const char* name;   // in messages: "SLAM map", "vocabulary"
  const char* whole;  // "the end of the <whole>"
};
constexpr FileKind kMapFile{kMagic, kSlamFileVersion, "SLAM map", "map"};
constexpr FileKind kVocabularyFile{
    {'M', 'M', 'V', 'O', 'C', 'A', 'B', '\n'}, kVocabularyFileVersion, "vocabulary", "vocabulary"};

// Header, payload, checksum around what `write` puts into the payload.
template <typename Write>
std::vector<unsigned char> frame(const FileKind& kind, Write&& write) {
  ByteWriter out;
  for (unsigned char c : kind.magic) out.u8(c);
  out.u32(kind.version);
  out.u64(0);  // the payload size, filled in below
  write(out);
  std::vector<unsigned char> bytes = out.take();
  const std::uint64_t payload = bytes.size() - kHeaderSize;
  for (int i = 0; i < 8; ++i) bytes[12 + i] = static_cast<unsigned char>(payload >> (8 * i));
  const std::uint32_t sum = crc32(bytes.data(), bytes.size());
  for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<unsigned char>(sum >> (8 * i)));
  return bytes;
}

// The payload's size after the header, magic, version, size and checksum are checked.
std::uint64_t unframe(const std::vector<unsigned char>& bytes, const FileKind& kind,
                      const std::filesystem::path& file) {
  const auto fail = [&](const std::string& what) { throw InputError(at_file(file, what)); };
  if (bytes.size() < kind.magic.size() ||
      std::memcmp(bytes.data(), kind.magic.data(), kind.magic.size()) != 0) {
    fail(std::string("not a minemap ") + kind.name + " (bad magic bytes)");
  }
  if (bytes.size() < kHeaderSize + kChecksumSize) {
    fail("file ends early (truncated?): " + std::to_string(bytes.size()) + " bytes");
  }
  const auto version = static_cast<std::uint32_t>(read_le(bytes.data() + 8, 4));
  if (version != kind.version) {
    fail(std::string(kind.name) + " format version " + std::to_string(version) +
         ", this build reads version " + std::to_string(kind.version));
  }
  const std::uint64_t payload = read_le(bytes.data() + 12, 8);
  const std::uint64_t available = bytes.size() - kHeaderSize - kChecksumSize;
  if (payload > available) {
    fail("file ends early (truncated?): payload of " + std::to_string(payload) +
         " bytes, the file holds " + std::to_string(available));
  }
  if (payload < available) {
    fail("unexpected bytes after the end of the " + std::string(kind.whole) + " (" +
         std::to_string(available - payload) + ")");
  }
  const std::size_t body = kHeaderSize + payload;
  const auto stored = static_cast<std::uint32_t>(read_le(bytes.data() + body, 4));
  if (crc32(bytes.data(), body) != stored) fail("checksum mismatch (the file is corrupt)");
  return payload;
}

void write_bytes_atomically(const std::filesystem::path& file,
                            const std::vector<unsigned char>& bytes) {
  io::write_atomically(file, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  });
}

}  // namespace

std::vector<unsigned char> encode_slam_state(const SlamState& state) {
  return frame(kMapFile, [&](ByteWriter& out) { write_payload(out, state); });
}

SlamState decode_slam_state(const std::vector<unsigned char>& bytes,
                            const std::filesystem::path& file) {
  const std::uint64_t payload = unframe(bytes, kMapFile, file);
  ByteReader in(bytes.data() + kHeaderSize, payload, file);
  SlamState state = read_payload(in);
  check_state(state, file);
  return state;
}

std::vector<unsigned char> encode_vocabulary(const TrainedVocabulary& vocabulary) {
  const KeyframeIndex::State index{vocabulary.tree, vocabulary.idf, {}};
  return frame(kVocabularyFile, [&](ByteWriter& out) { write_index(out, index); });
}

TrainedVocabulary decode_vocabulary(const std::vector<unsigned char>& bytes,
                                    const std::filesystem::path& file) {
  const std::uint64_t payload = unframe(bytes, kVocabularyFile, file);
  ByteReader in(bytes.data() + kHeaderSize, payload, file);
  KeyframeIndex::State index = read_index(in);
  if (in.remaining() != 0) in.fail("unread bytes at the end of the vocabulary");
  if (!index.vectors.empty()) in.fail("a vocabulary file holds no keyframe vectors");
  if (index.vocabulary.words == 0) in.fail("the vocabulary is empty");
  check_index(index, file);
  return {std::move(index.vocabulary), std::move(index.idf)};
}

void write_vocabulary_file(const std::filesystem::path& file, const TrainedVocabulary& vocabulary) {
  write_bytes_atomically(file, encode_vocabulary(vocabulary));
}

TrainedVocabulary read_vocabulary_file(const std::filesystem::path& file) {
  return decode_vocabulary(io::read_file_bytes(file), file);
}

void write_slam_file(const std::filesystem::path& file, const SlamState& state) {
  write_bytes_atomically(file, encode_slam_state(state));
}

SlamState read_slam_file(const std::filesystem::path& file) {
  return decode_slam_state(io::read_file_bytes(file), file);
}

namespace {

std::string describe(const SlamSensor& s) {
  std::ostringstream text;
  text.precision(17);
  const PinholeCamera& c = s.camera;
  text << c.width << "x" << c.height << " fx " << c.fx << " fy " << c.fy << " cx " << c.cx << " cy "
       << c.cy << " distortion " << c.distortion.k1 << " " << c.distortion.k2 << " "
       << c.distortion.p1 << " " << c.distortion.p2 << " " << c.distortion.k3 << ", "
       << s.orb_levels << " ORB levels x " << s.orb_scale_factor;
  return text.str();
}

}  // namespace

void check_sensor(const SlamSensor& map, const SlamSensor& run, const std::filesystem::path& file) {
  const PinholeCamera& a = map.camera;
  const PinholeCamera& b = run.camera;
  const bool same = a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
                    a.cx == b.cx && a.cy == b.cy && a.distortion.k1 == b.distortion.k1 &&
                    a.distortion.k2 == b.distortion.k2 && a.distortion.p1 == b.distortion.p1 &&
                    a.distortion.p2 == b.distortion.p2 && a.distortion.k3 == b.distortion.k3 &&
                    map.orb_levels == run.orb_levels &&
                    map.orb_scale_factor == run.orb_scale_factor;
  if (!same) {
    throw InputError(at_file(file, "the map was made with camera " + describe(map) +
                                       "; this run's is " + describe(run)));
  }
}

}  // namespace minemap::slam
