// Applying one scan's marks: a serial pass creates blocks and allocates the children that
// must become dense, a parallel pass updates each block (blocks are disjoint), and a
// final serial pass collapses children that became uniform and gathers the changes.

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <bit>

#include "minemap/occupancy/occupancy_map.hpp"

namespace minemap::occupancy {

namespace {

constexpr std::uint64_t kAll = ~std::uint64_t{0};

// A uniform child stays uniform when one update covers all of its voxels.
bool stays_uniform(std::uint64_t occupied, std::uint64_t free) {
  return occupied == kAll || (free == kAll && occupied == 0);
}

struct BlockTask {
  std::uint32_t block = 0;
  std::uint8_t fill = 0;      // children just made dense, to fill from their uniform value
  std::uint8_t collapse = 0;  // dense children to check for uniformity afterwards
};

}  // namespace

void OccupancyMap::apply_marks(std::vector<BlockMarks>& marks, IntegrationStats& stats) {
  std::vector<BlockTask> tasks(marks.size());
  for (std::size_t i = 0; i < marks.size(); ++i) {
    const BlockMarks& m = marks[i];
    tasks[i].block = get_or_create_block(m.block);
    Block& b = blocks_[tasks[i].block];
    for (int c = 0; c < kBlockChildren; ++c) {
      stats.voxels_hit += static_cast<std::size_t>(std::popcount(m.occupied[c]));
      stats.voxels_missed += static_cast<std::size_t>(std::popcount(m.free[c]));
      if ((m.occupied[c] | m.free[c]) == 0) continue;
      if (b.dense[c] == kUniform && !stays_uniform(m.occupied[c], m.free[c])) {
        b.dense[c] = allocate_child();
        tasks[i].fill |= static_cast<std::uint8_t>(1u << c);
      }
      if (b.dense[c] != kUniform) tasks[i].collapse |= static_cast<std::uint8_t>(1u << c);
    }
  }
  stats.blocks_touched = marks.size();
  const bool track = config_.track_changes;
  std::vector<std::vector<VoxelKey>> changes(track ? marks.size() : 0);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, marks.size(), 16),
      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          const BlockMarks& m = marks[i];
          Block& b = blocks_[tasks[i].block];
          for (int c = 0; c < kBlockChildren; ++c) {
            if ((m.occupied[c] | m.free[c]) == 0) continue;
            if (b.dense[c] == kUniform) {
              const float before = b.uniform[c];
              b.uniform[c] =
                  model_.update(before, m.occupied[c] == kAll ? model_.hit : model_.miss);
              if (track && model_.classify(before) != model_.classify(b.uniform[c])) {
                for (int v = 0; v < kChildVoxels; ++v)
                  changes[i].push_back(voxel_in_child(m.block, c, v));
              }
              continue;
            }
            Child& values = dense_[b.dense[c]];
            if (tasks[i].fill & (1u << c)) values.fill(b.uniform[c]);
            for (std::uint64_t bits = m.occupied[c] | m.free[c]; bits != 0; bits &= bits - 1) {
              const int v = std::countr_zero(bits);
              const float before = values[v];
              const bool hit = (m.occupied[c] >> v) & 1u;
              values[v] = model_.update(before, hit ? model_.hit : model_.miss);
              if (track && model_.classify(before) != model_.classify(values[v])) {
                changes[i].push_back(voxel_in_child(m.block, c, v));
              }
            }
          }
        }
      });
  for (std::size_t i = 0; i < marks.size(); ++i) {
    Block& b = blocks_[tasks[i].block];
    for (int c = 0; c < kBlockChildren; ++c) {
      if (tasks[i].collapse & (1u << c)) collapse_if_uniform(b, c);
    }
    if (track) changes_.insert(changes_.end(), changes[i].begin(), changes[i].end());
  }
}

}  // namespace minemap::occupancy
