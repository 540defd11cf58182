#include "minemap/occupancy/octomap_interop.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/binary_buffer.hpp"
#include "minemap/occupancy/map_file.hpp"

namespace minemap::occupancy {

namespace {

// OctoMap's keys are voxel coordinates offset by 2^15.
constexpr std::int32_t kOctomapKeyOffset = 32768;

octomap::OcTreeKey octomap_key(const VoxelKey& k) {
  octomap::OcTreeKey key;
  for (int i = 0; i < 3; ++i) {
    const std::int32_t shifted = k[i] + kOctomapKeyOffset;
    if (shifted < 0 || shifted > 65535) {
      throw InputError("voxel (" + std::to_string(k.x) + ", " + std::to_string(k.y) + ", " +
                       std::to_string(k.z) + ") lies beyond OctoMap's key range (+-32768 voxels)");
    }
    key[i] = static_cast<octomap::key_type>(shifted);
  }
  return key;
}

// liboctomap's readers recurse as deep as a file's child bits say and read on past its end, so
// a corrupt file overflows the stack. The node stream is walked here first, no deeper than
// OctoMap's 16 levels and within the file, and must hold the node count of the header.
constexpr int kOctomapDepth = 16;

struct OctomapHeader {
  std::string id;
  unsigned size = 0;
  double res = 0.0;
  std::size_t data_offset = 0;
};

void skip_line(std::istream& in) {
  char c = 0;
  do {
    c = static_cast<char>(in.get());
  } while (in.good() && c != '\n');
}

// octomap::AbstractOcTree::readHeader's grammar, token by token, after the first line.
OctomapHeader read_octomap_header(std::istream& in, const std::filesystem::path& file) {
  OctomapHeader h;
  std::string token;
  bool data = false;
  while (in.good() && !data) {
    in >> token;
    if (token == "data") {
      data = true;
      skip_line(in);
    } else if (token == "id") {
      in >> h.id;
    } else if (token == "res") {
      in >> h.res;
    } else if (token == "size") {
      in >> h.size;
    } else {
      skip_line(in);  // a comment or a keyword liboctomap skips
    }
  }
  if (!data) throw InputError(at_file(file, "OctoMap header has no 'data' line"));
  if (!std::isfinite(h.res) || h.res <= 0.0)
    throw InputError(at_file(file, "OctoMap resolution " + std::to_string(h.res) + " is invalid"));
  const std::streamoff offset = in.tellg();
  h.data_offset = offset < 0 ? SIZE_MAX : static_cast<std::size_t>(offset);
  return h;
}

struct NodeStream {
  const std::vector<unsigned char>& bytes;
  std::size_t offset;
  const std::filesystem::path& file;
  const unsigned char* take(std::size_t n) {
    if (offset > bytes.size() || n > bytes.size() - offset)
      throw InputError(at_file(file, "OctoMap node data ends early (truncated?)"));
    offset += n;
    return bytes.data() + offset - n;
  }
  InputError too_deep() const {
    return InputError(at_file(file, "OctoMap nodes nest deeper than 16 levels (corrupt)"));
  }
};

// .bt: two bytes per inner node, two bits per child (1 free, 2 occupied, 3 inner); returns the
// nodes of the subtree.
std::size_t walk_binary_node(NodeStream& s, int depth) {
  const unsigned char* bits = s.take(2);
  std::size_t nodes = 1;
  for (int child = 0; child < 8; ++child) {
    const int kind = (bits[child / 4] >> (2 * (child % 4))) & 3;
    if (kind == 0) continue;
    if (kind != 3) {
      ++nodes;
    } else if (depth + 1 >= kOctomapDepth) {
      throw s.too_deep();
    }
  }
  for (int child = 0; child < 8; ++child) {
    if (((bits[child / 4] >> (2 * (child % 4))) & 3) == 3) nodes += walk_binary_node(s, depth + 1);
  }
  return nodes;
}

// .ot: each node a float log-odds and a byte of child bits, children depth-first.
std::size_t walk_full_node(NodeStream& s, int depth) {
  float log_odds = 0.0f;
  std::memcpy(&log_odds, s.take(sizeof log_odds), sizeof log_odds);
  if (!std::isfinite(log_odds))
    throw InputError(at_file(s.file, "OctoMap node value is not finite"));
  const unsigned char children = *s.take(1);
  if (children != 0 && depth >= kOctomapDepth) throw s.too_deep();
  std::size_t nodes = 1;
  for (int child = 0; child < 8; ++child) {
    if (children >> child & 1) nodes += walk_full_node(s, depth + 1);
  }
  return nodes;
}

// Checks the file's header and node stream as liboctomap will read them (binary: .bt).
void check_octomap_file(const std::filesystem::path& file, bool binary) {
  std::ifstream in(file, std::ios::binary);
  std::string first_line;
  std::getline(in, first_line);
  const OctomapHeader h = read_octomap_header(in, file);
  if (!binary && h.id != "OcTree")
    throw InputError(at_file(file, "OctoMap file holds a '" + h.id + "', not an OcTree"));
  if (h.size == 0) return;  // liboctomap reads no nodes
  const std::vector<unsigned char> bytes = io::read_file_bytes(file);
  NodeStream stream{bytes, h.data_offset, file};
  const std::size_t nodes = binary ? walk_binary_node(stream, 0) : walk_full_node(stream, 0);
  if (nodes != h.size) {
    throw InputError(at_file(file, "OctoMap header says " + std::to_string(h.size) +
                                       " nodes, the data holds " + std::to_string(nodes)));
  }
}

}  // namespace

std::unique_ptr<octomap::OcTree> to_octree(const OccupancyMap& map) {
  const OccupancyConfig& c = map.config();
  auto tree = std::make_unique<octomap::OcTree>(c.resolution_m);
  tree->setProbHit(c.prob_hit);
  tree->setProbMiss(c.prob_miss);
  tree->setClampingThresMin(c.clamp_min);
  tree->setClampingThresMax(c.clamp_max);
  tree->setOccupancyThres(c.occupied_threshold);
  map.for_each_known_voxel(
      [&](const VoxelKey& k, float value) { tree->setNodeValue(octomap_key(k), value, true); });
  tree->updateInnerOccupancy();
  tree->prune();
  return tree;
}

OccupancyMap from_octree(const octomap::OcTree& tree, OccupancyConfig base) {
  base.resolution_m = tree.getResolution();
  base.prob_hit = tree.getProbHit();
  base.prob_miss = tree.getProbMiss();
  base.clamp_min = tree.getClampingThresMin();
  base.clamp_max = tree.getClampingThresMax();
  base.free_threshold = base.occupied_threshold = tree.getOccupancyThres();
  OccupancyMap map(base);
  const unsigned max_depth = tree.getTreeDepth();
  // A leaf near the root is a cube of up to 2^16 voxels a side: a corrupt (or far too coarse)
  // file's would fill memory block by block. 2^20 blocks of 8^3 voxels: a 100 m x 4.5 m x
  // 3.6 m roadway at 5 cm fills at most ~25,000.
  constexpr double kMaxImportBlocks = 1048576.0;
  double blocks = 0.0;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const int level = static_cast<int>(max_depth - it.getDepth());
    blocks += level > 3 ? std::pow(8.0, level - 3) : 1.0;
  }
  if (blocks > kMaxImportBlocks) {
    throw InputError("the OctoMap's leaves would fill " + std::to_string(blocks) +
                     " blocks of 8^3 voxels (more than 2^20): corrupt or far too coarse");
  }
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey key = it.getIndexKey();
    const VoxelKey lo{key[0] - kOctomapKeyOffset, key[1] - kOctomapKeyOffset,
                      key[2] - kOctomapKeyOffset};
    map.set_cube(lo, static_cast<int>(max_depth - it.getDepth()), it->getLogOdds());
  }
  return map;
}

void write_octomap_bt(const std::filesystem::path& file, const OccupancyMap& map) {
  const std::unique_ptr<octomap::OcTree> tree = to_octree(map);
  io::write_atomically(file, [&](std::ostream& out) {
    if (!tree->writeBinary(out))
      throw InputError(at_file(file, "liboctomap failed to write the .bt file"));
  });
}

void write_octomap_ot(const std::filesystem::path& file, const OccupancyMap& map) {
  const std::unique_ptr<octomap::OcTree> tree = to_octree(map);
  io::write_atomically(file, [&](std::ostream& out) {
    if (!tree->write(out))
      throw InputError(at_file(file, "liboctomap failed to write the .ot file"));
  });
}

namespace {

// from_octree, its errors naming the file.
OccupancyMap from_octree_of(const std::filesystem::path& file, const octomap::OcTree& tree,
                            const OccupancyConfig& base) {
  try {
    return from_octree(tree, base);
  } catch (const InputError& e) {
    throw InputError(at_file(file, e.what()));
  }
}

}  // namespace

OccupancyMap read_octomap(const std::filesystem::path& file, OccupancyConfig base) {
  if (!std::filesystem::is_regular_file(file)) throw InputError(at_file(file, "file not found"));
  std::ifstream in(file, std::ios::binary);
  std::string first_line;
  std::getline(in, first_line);
  in.seekg(0);
  if (first_line.rfind("# Octomap OcTree binary file", 0) == 0) {
    check_octomap_file(file, true);
    octomap::OcTree tree(0.1);
    if (!tree.readBinary(in)) throw InputError(at_file(file, "not a readable OctoMap .bt file"));
    return from_octree_of(file, tree, base);
  }
  if (first_line.rfind("# Octomap OcTree file", 0) == 0) {
    check_octomap_file(file, false);
    std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(in));
    auto* octree = dynamic_cast<octomap::OcTree*>(tree.get());
    if (!octree)
      throw InputError(at_file(file, "not a readable OctoMap .ot file holding an OcTree"));
    return from_octree_of(file, *octree, base);
  }
  throw InputError(at_file(file, "not an OctoMap file (no '# Octomap OcTree' header)"));
}

OccupancyMap read_map_file(const std::filesystem::path& file) {
  const auto extension = file.extension();
  return extension == ".bt" || extension == ".ot" ? read_octomap(file) : load_map(file);
}

}  // namespace minemap::occupancy
