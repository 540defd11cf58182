#include "minemap/occupancy/occupancy_map.hpp"

#include <algorithm>
#include <string>

#include "minemap/core/error.hpp"

namespace minemap::occupancy {

namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw InputError("occupancy config: " + what);
}

bool is_probability(double p) { return p > 0.0 && p < 1.0; }

}  // namespace

void OccupancyConfig::validate() const {
  require(std::isfinite(resolution_m) && resolution_m > 0.0,
          "resolution_m must be positive, got " + std::to_string(resolution_m));
  require(is_probability(prob_hit) && prob_hit > 0.5,
          "prob_hit must lie in (0.5, 1), got " + std::to_string(prob_hit));
  require(is_probability(prob_miss) && prob_miss < 0.5,
          "prob_miss must lie in (0, 0.5), got " + std::to_string(prob_miss));
  require(is_probability(clamp_min) && is_probability(clamp_max) && clamp_min < clamp_max,
          "clamping needs 0 < clamp_min < clamp_max < 1, got " + std::to_string(clamp_min) +
              " and " + std::to_string(clamp_max));
  require(is_probability(free_threshold) && is_probability(occupied_threshold) &&
              free_threshold <= occupied_threshold,
          "thresholds need 0 < free_threshold <= occupied_threshold < 1, got " +
              std::to_string(free_threshold) + " and " + std::to_string(occupied_threshold));
  require(std::isfinite(max_range_m), "max_range_m must be finite");
}

const char* to_string(VoxelState state) {
  switch (state) {
    case VoxelState::kFree:
      return "free";
    case VoxelState::kOccupied:
      return "occupied";
    case VoxelState::kUnknown:
      return "unknown";
  }
  return "unknown";
}

OccupancyMap::OccupancyMap(OccupancyConfig config)
    : config_((config.validate(), config)),
      model_(config_),
      inverse_resolution_(1.0 / config_.resolution_m) {}

std::uint64_t OccupancyMap::pack(const VoxelKey& block) {
  constexpr std::uint64_t mask = (std::uint64_t{1} << 21) - 1;
  return ((static_cast<std::uint64_t>(block.x) & mask) << 42) |
         ((static_cast<std::uint64_t>(block.y) & mask) << 21) |
         (static_cast<std::uint64_t>(block.z) & mask);
}

std::uint32_t OccupancyMap::get_or_create_block(const VoxelKey& block) {
  const auto next = static_cast<std::uint32_t>(blocks_.size());
  const std::uint32_t index = index_.insert(pack(block), next);
  if (index == next) {
    Block b;
    b.uniform.fill(kUnknownLogOdds);
    b.dense.fill(kUniform);
    blocks_.push_back(b);
    block_coords_.push_back(block);
  }
  return index;
}

std::uint32_t OccupancyMap::allocate_child() {
  if (!free_dense_.empty()) {
    const std::uint32_t index = free_dense_.back();
    free_dense_.pop_back();
    return index;
  }
  return dense_.push();
}

void OccupancyMap::release_child(std::uint32_t index) { free_dense_.push_back(index); }

void OccupancyMap::collapse_if_uniform(Block& b, int child) {
  if (b.dense[child] == kUniform) return;
  const Child& values = dense_[b.dense[child]];
  if (std::all_of(values.begin() + 1, values.end(), [&](float v) { return v == values[0]; })) {
    b.uniform[child] = values[0];
    release_child(b.dense[child]);
    b.dense[child] = kUniform;
  }
}

float OccupancyMap::log_odds(const VoxelKey& key) const {
  const std::uint32_t b = find_block(block_of(key));
  if (b == BlockIndex::kMissing) return kUnknownLogOdds;
  return child_value(blocks_[b], child_of(key), voxel_of(key));
}

std::optional<double> OccupancyMap::probability(const Eigen::Vector3d& point_world) const {
  const float value = log_odds(key(point_world));
  if (!is_known(value)) return std::nullopt;
  return occupancy::probability(value);
}

void OccupancyMap::set_log_odds(const VoxelKey& key, float value) {
  Block& b = blocks_[get_or_create_block(block_of(key))];
  const int c = child_of(key);
  if (b.dense[c] == kUniform) {
    if (b.uniform[c] == value) return;
    const std::uint32_t index = allocate_child();
    dense_[index].fill(b.uniform[c]);
    b.dense[c] = index;
  }
  dense_[b.dense[c]][voxel_of(key)] = value;
  collapse_if_uniform(b, c);
}

void OccupancyMap::set_cube(const VoxelKey& lo, int level, float value) {
  const std::int32_t edge = std::int32_t{1} << level;
  if (level < 2) {
    for (std::int32_t i = 0; i < edge * edge * edge; ++i) {
      set_log_odds({lo.x + i % edge, lo.y + (i / edge) % edge, lo.z + i / (edge * edge)}, value);
    }
    return;
  }
  for (std::int32_t z = lo.z; z < lo.z + edge; z += kChildEdge) {
    for (std::int32_t y = lo.y; y < lo.y + edge; y += kChildEdge) {
      for (std::int32_t x = lo.x; x < lo.x + edge; x += kChildEdge) {
        const VoxelKey k{x, y, z};
        Block& b = blocks_[get_or_create_block(block_of(k))];
        const int c = child_of(k);
        if (b.dense[c] != kUniform) release_child(b.dense[c]);
        b.dense[c] = kUniform;
        b.uniform[c] = value;
      }
    }
  }
}

void OccupancyMap::set_block(const BlockData& data) {
  const std::uint32_t index = get_or_create_block(data.block);
  Block& b = blocks_[index];
  if (config_.track_changes) {  // the voxels whose state the new values change
    for (int c = 0; c < kBlockChildren; ++c) {
      for (int v = 0; v < kChildVoxels; ++v) {
        const float now = data.dense[c] ? data.dense[c][v] : data.uniform[c];
        if (model_.classify(child_value(b, c, v)) != model_.classify(now)) {
          changes_.push_back(voxel_in_child(data.block, c, v));
        }
      }
    }
  }
  for (int c = 0; c < kBlockChildren; ++c) {
    if (b.dense[c] != kUniform) release_child(b.dense[c]);
    b.dense[c] = kUniform;
    b.uniform[c] = data.uniform[c];
    if (data.dense[c]) {
      b.dense[c] = allocate_child();
      std::copy_n(data.dense[c], kChildVoxels, dense_[b.dense[c]].begin());
      collapse_if_uniform(b, c);
    }
  }
}

BlockData OccupancyMap::block(std::size_t index) const {
  const Block& b = blocks_.at(index);
  BlockData data{block_coords_[index], b.uniform, {}};
  for (int c = 0; c < kBlockChildren; ++c) {
    data.dense[c] = b.dense[c] == kUniform ? nullptr : dense_[b.dense[c]].data();
  }
  return data;
}

std::optional<BlockData> OccupancyMap::find_block_data(const VoxelKey& block_coords) const {
  const std::uint32_t b = find_block(block_coords);
  if (b == BlockIndex::kMissing) return std::nullopt;
  return block(b);
}

void OccupancyMap::prune() {
  for (Block& b : blocks_) {
    for (int c = 0; c < kBlockChildren; ++c) collapse_if_uniform(b, c);
  }
}

void OccupancyMap::compress_max_likelihood() {
  const auto most_likely = [this](float v) {
    switch (model_.classify(v)) {
      case VoxelState::kOccupied:
        return model_.max;
      case VoxelState::kFree:
        return model_.min;
      case VoxelState::kUnknown:
        return v;
    }
    return v;
  };
  for (Block& b : blocks_) {
    for (int c = 0; c < kBlockChildren; ++c) {
      if (b.dense[c] == kUniform) {
        b.uniform[c] = most_likely(b.uniform[c]);
      } else {
        for (float& v : dense_[b.dense[c]]) v = most_likely(v);
      }
    }
  }
  prune();
}

std::vector<VoxelKey> OccupancyMap::take_changes() {
  std::vector<VoxelKey> changes = std::move(changes_);
  changes_.clear();
  std::sort(changes.begin(), changes.end());
  changes.erase(std::unique(changes.begin(), changes.end()), changes.end());
  return changes;
}

std::size_t OccupancyMap::memory_bytes() const {
  return sizeof(*this) + blocks_.capacity() * sizeof(Block) +
         block_coords_.capacity() * sizeof(VoxelKey) + index_.memory_bytes() +
         dense_.memory_bytes() + free_dense_.capacity() * sizeof(std::uint32_t) +
         changes_.capacity() * sizeof(VoxelKey);
}

MapStats OccupancyMap::stats() const {
  MapStats s;
  s.blocks = blocks_.size();
  const auto count = [&](float v, std::uint64_t n) {
    switch (model_.classify(v)) {
      case VoxelState::kFree:
        s.free_voxels += n;
        break;
      case VoxelState::kOccupied:
        s.occupied_voxels += n;
        break;
      case VoxelState::kUnknown:
        if (is_known(v)) s.uncertain_voxels += n;
        break;
    }
  };
  for (const Block& b : blocks_) {
    const bool whole =
        std::all_of(b.dense.begin(), b.dense.end(),
                    [](std::uint32_t d) { return d == kUniform; }) &&
        std::all_of(b.uniform.begin(), b.uniform.end(), [&](float v) { return v == b.uniform[0]; });
    if (whole && is_known(b.uniform[0])) ++s.leaves;
    for (int c = 0; c < kBlockChildren; ++c) {
      if (b.dense[c] == kUniform) {
        ++s.uniform_children;
        count(b.uniform[c], kChildVoxels);
        if (!whole && is_known(b.uniform[c])) ++s.leaves;
        continue;
      }
      ++s.dense_children;
      for (float v : dense_[b.dense[c]]) {
        count(v, 1);
        if (is_known(v)) ++s.leaves;
      }
    }
  }
  s.memory_bytes = memory_bytes();
  return s;
}

}  // namespace minemap::occupancy
