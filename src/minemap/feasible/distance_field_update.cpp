// The distance field's incremental update, pass by pass.
//
// The full build runs three separable passes: along x (squared distance to the nearest
// obstacle on the voxel's x line), then along y over those values, then along z. A pass's
// value at a voxel depends only on its input within the cap along its line, so when inputs
// change, only the lines through them need the pass again, and only within the cap of each
// change; the voxels whose output changes are the next pass's changed inputs. Each line is
// recomputed with the same lower envelope as the full build, over the same window, so the
// result equals a full rebuild exactly.

#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <limits>

#include "minemap/core/radix_sort.hpp"
#include "minemap/feasible/distance_field.hpp"
#include "minemap/feasible/edt.hpp"

namespace minemap::feasible {

namespace {

constexpr int kStride[3] = {1, 8, 64};  // of x, y, z inside a block's 512 values

int index_in_block(const VoxelKey& k) { return (k.x & 7) | ((k.y & 7) << 3) | ((k.z & 7) << 6); }

// A voxel's place in one pass's order, in one 64-bit key: from the top, its block column,
// its line in the column, its position along the line, and a flag (bit 0). Coordinates count
// from the domain's corner with as many bits as the domain needs (at most 63 in all).
class PassOrder {
 public:
  PassOrder(const VoxelKey& lo, const VoxelKey& hi, int axis)
      : base_(lo), axis_(axis), u_((axis + 1) % 3), w_((axis + 2) % 3) {
    for (int a = 0; a < 3; ++a) {
      bits_[a] = std::bit_width(static_cast<std::uint32_t>(hi[a] - lo[a]));
    }
    position_shift_ = 1;
    line_shift_ = 1 + bits_[axis_];
    column_shift_ = line_shift_ + 6;
    u_shift_ = column_shift_;
    w_shift_ = u_shift_ + bits_[u_] - 3;
    total_bits_ = w_shift_ + bits_[w_] - 3;
  }
  // Whether every key of the domain fits 64 bits.
  [[nodiscard]] bool fits() const { return total_bits_ <= 64; }
  [[nodiscard]] int total_bits() const { return total_bits_; }

  [[nodiscard]] std::uint64_t pack(const VoxelKey& k, bool flag) const {
    const auto r = [&](int i) { return static_cast<std::uint64_t>(k[i] - base_[i]); };
    return (r(w_) >> 3) << w_shift_ | (r(u_) >> 3) << u_shift_ | (r(w_) & 7) << (line_shift_ + 3) |
           (r(u_) & 7) << line_shift_ | r(axis_) << position_shift_ |
           static_cast<std::uint64_t>(flag);
  }
  [[nodiscard]] VoxelKey unpack(std::uint64_t key) const {
    VoxelKey k;
    k[w_] =
        base_[w_] + static_cast<int>(((key >> w_shift_) << 3) | ((key >> (line_shift_ + 3)) & 7));
    k[u_] = base_[u_] + static_cast<int>((((key >> u_shift_) & mask(bits_[u_] - 3)) << 3) |
                                         ((key >> line_shift_) & 7));
    k[axis_] = base_[axis_] + position(key);
    return k;
  }
  [[nodiscard]] std::uint64_t line(std::uint64_t key) const { return key >> line_shift_; }
  [[nodiscard]] std::uint64_t column(std::uint64_t key) const { return key >> column_shift_; }
  // Relative to the domain's corner.
  [[nodiscard]] int position(std::uint64_t key) const {
    return static_cast<int>((key >> position_shift_) & mask(bits_[axis_]));
  }

 private:
  static std::uint64_t mask(int bits) { return (std::uint64_t{1} << bits) - 1; }
  VoxelKey base_;
  int axis_, u_, w_;
  int bits_[3] = {0, 0, 0};
  int position_shift_ = 1, line_shift_ = 0, column_shift_ = 0, u_shift_ = 0, w_shift_ = 0;
  int total_bits_ = 0;
};

}  // namespace

// Block indices along one block column (the blocks a line along the axis passes through),
// looked up once per column: the keys of a pass come sorted column by column.
class DistanceField::LineCache {
 public:
  LineCache(const DistanceField& field, int axis) : field_(field), axis_(axis) {}

  // The field's block at block coordinate bc along the axis in the column through voxel
  // `line`; -1 where the field holds none (an obstacle block).
  std::int32_t block(const VoxelKey& line, int bc) {
    const int u = (axis_ + 1) % 3, w = (axis_ + 2) % 3;
    const int bu = line[u] >> 3, bw = line[w] >> 3;
    if (slots_.empty() || bu != column_u_ || bw != column_w_) {
      column_u_ = bu;
      column_w_ = bw;
      base_ = bc;
      slots_.assign(1, kUnseen);
    }
    if (bc < base_) {
      slots_.insert(slots_.begin(), static_cast<std::size_t>(base_ - bc), kUnseen);
      base_ = bc;
    } else if (bc >= base_ + static_cast<int>(slots_.size())) {
      slots_.resize(static_cast<std::size_t>(bc - base_ + 1), kUnseen);
    }
    std::int32_t& slot = slots_[static_cast<std::size_t>(bc - base_)];
    if (slot == kUnseen) {
      VoxelKey b;
      b[axis_] = bc;
      b[u] = bu;
      b[w] = bw;
      slot = field_.find(b);
    }
    return slot;
  }

 private:
  static constexpr std::int32_t kUnseen = -2;
  const DistanceField& field_;
  int axis_;
  int column_u_ = 0, column_w_ = 0, base_ = 0;
  std::vector<std::int32_t> slots_;
};

std::uint16_t* DistanceField::pass_values(int axis, std::int32_t block) {
  const auto b = static_cast<std::size_t>(block);
  if (axis == 0) return passes_[b].x.data();
  if (axis == 1) return passes_[b].xy.data();
  return values_[b].data();
}

bool DistanceField::update_lines(std::span<const SiteChange> moved, DistanceFieldUpdate& stats) {
  const PassOrder first(domain_->lo, domain_->hi, 0);
  if (!first.fits()) return false;
  std::vector<std::uint64_t> keys;
  keys.reserve(moved.size());
  for (const SiteChange& m : moved) keys.push_back(first.pack(m.key, m.site));
  for (int axis = 0; axis < 3; ++axis) {
    sort_unique(keys, first.total_bits());  // a pass makes up to a few 100 000 keys
    if (axis == 0) stats.moved_voxels = keys.size();
    keys = redo_pass(axis, keys, stats);
    stats.pass_changes[axis] = keys.size();
  }
  return true;
}

// Redoes a pass on the clusters of one chunk of keys: changes on one line no more than 2 cap
// apart, so that the windows of neighbouring clusters do not overlap.
class DistanceField::LinePass {
 public:
  LinePass(DistanceField& field, int axis)
      : field_(field),
        cache_(field, axis),
        order_(field.domain_->lo, field.domain_->hi, axis),
        next_(field.domain_->lo, field.domain_->hi, (axis + 1) % 3),
        axis_(axis),
        stride_(kStride[axis]),
        cap_(field.cap_cells_) {}

  void run(std::span<const std::uint64_t> keys) {
    std::size_t i = 0;
    while (i < keys.size()) {
      std::size_t j = i + 1;
      while (j < keys.size() && order_.line(keys[j]) == order_.line(keys[i]) &&
             order_.position(keys[j]) - order_.position(keys[j - 1]) <= 2 * cap_) {
        ++j;
      }
      cluster(keys.subspan(i, j - i));
      i = j;
    }
  }

  std::vector<std::uint64_t> changed;  // in the next pass's order
  std::size_t window_voxels = 0;

 private:
  // Pass `array`'s values at [lo, hi] on the line into dst (0 in obstacle blocks, kFar past
  // the cap); with `sites`, the obstacle pattern instead (0 at obstacles, kFar elsewhere).
  void gather(int array, bool sites, int lo, int hi, std::vector<std::int32_t>& dst) {
    dst.assign(static_cast<std::size_t>(hi - lo + 1), 0);
    for (int bc = lo >> 3; bc <= hi >> 3; ++bc) {
      const std::int32_t b = cache_.block(line_, bc);
      if (b < 0) continue;
      const std::uint16_t* v = field_.pass_values(array, b) + offset_;
      const int c0 = std::max(lo, bc * 8), c1 = std::min(hi, bc * 8 + 7);
      std::int32_t* slot = dst.data() + (c0 - lo);
      for (int c = c0; c <= c1; ++c, ++slot) {
        const std::uint16_t value = v[(c & 7) * stride_];
        if (sites) {
          *slot = value == kObstacle ? 0 : kFar;
        } else {
          *slot = value == kBeyond ? kFar : value;
        }
      }
    }
  }

  void cluster(std::span<const std::uint64_t> keys) {
    line_ = order_.unpack(keys.front());
    offset_ = index_in_block(line_) - (line_[axis_] & 7) * stride_;
    const int base = field_.domain_->lo[axis_];
    const int first = order_.position(keys.front()) + base;
    const int last = order_.position(keys.back()) + base;
    // The output at c can change only where a changed input's parabola reaches the old
    // output: (c - p)^2 <= old(c) for some change p. The square root of a pass's output is a
    // distance along the line, so once (c - p)^2 > old(c) it stays so further out. Left of
    // the cluster the first change is the nearest, right of it the last: walking out from
    // those two until the test fails bounds every change's reach.
    const int old_lo = first - cap_;
    gather(axis_, false, old_lo, last + cap_, old_);
    const auto old_at = [&](int c) { return old_[static_cast<std::size_t>(c - old_lo)]; };
    int out_lo = first, out_hi = last;
    while (first - out_lo < cap_ &&
           (first - out_lo + 1) * (first - out_lo + 1) <= old_at(out_lo - 1)) {
      --out_lo;
    }
    while (out_hi - last < cap_ &&
           (out_hi - last + 1) * (out_hi - last + 1) <= old_at(out_hi + 1)) {
      ++out_hi;
    }
    const int read_lo = out_lo - cap_, read_hi = out_hi + cap_;
    gather(std::max(axis_ - 1, 0), axis_ == 0, read_lo, read_hi, line_values_);
    if (axis_ == 0) {  // the new obstacle pattern
      for (const std::uint64_t key : keys) {
        line_values_[static_cast<std::size_t>(order_.position(key) + base - read_lo)] =
            (key & 1) != 0 ? 0 : kFar;
      }
    }
    squared_distance_1d(line_values_.data(), line_values_.size(), 1, cap_ * cap_, scratch_);
    window_voxels += line_values_.size();
    VoxelKey k = line_;
    for (int bc = out_lo >> 3; bc <= out_hi >> 3; ++bc) {
      const std::int32_t b = cache_.block(line_, bc);
      if (b < 0) continue;
      std::uint16_t* v = field_.pass_values(axis_, b) + offset_;
      const int c0 = std::max(out_lo, bc * 8), c1 = std::min(out_hi, bc * 8 + 7);
      for (int c = c0; c <= c1; ++c) {
        const std::int32_t d = line_values_[static_cast<std::size_t>(c - read_lo)];
        if (d == old_at(c)) continue;
        v[(c & 7) * stride_] = d >= kFar ? kBeyond : static_cast<std::uint16_t>(d);
        k[axis_] = c;
        changed.push_back(next_.pack(k, false));
      }
    }
  }

  DistanceField& field_;
  LineCache cache_;
  PassOrder order_, next_;
  int axis_, stride_, cap_;
  VoxelKey line_;
  int offset_ = 0;  // of the line's voxels in a block, less the coordinate along it
  EnvelopeScratch scratch_;
  std::vector<std::int32_t> old_, line_values_;
};

// The keys are split into chunks at block columns, which run in parallel: a line's voxels
// belong to one chunk, and a pass reads one array and writes another (the x pass reads its
// own zeros, on its own line only).
std::vector<std::uint64_t> DistanceField::redo_pass(int axis, std::span<const std::uint64_t> keys,
                                                    DistanceFieldUpdate& stats) {
  const PassOrder order(domain_->lo, domain_->hi, axis);
  std::vector<std::size_t> chunks{0};
  constexpr std::size_t kChunk = 2048;
  for (std::size_t i = kChunk; i < keys.size(); ++i) {
    if (i - chunks.back() < kChunk) continue;
    if (order.column(keys[i]) != order.column(keys[i - 1])) chunks.push_back(i);
  }
  chunks.push_back(keys.size());
  std::vector<LinePass> passes;
  passes.reserve(chunks.size() - 1);
  for (std::size_t c = 0; c + 1 < chunks.size(); ++c) passes.emplace_back(*this, axis);
  tbb::parallel_for(std::size_t{0}, passes.size(), [&](std::size_t c) {
    passes[c].run(keys.subspan(chunks[c], chunks[c + 1] - chunks[c]));
  });
  std::vector<std::uint64_t> changed;
  for (const LinePass& p : passes) {
    stats.window_voxels += p.window_voxels;
    changed.insert(changed.end(), p.changed.begin(), p.changed.end());
  }
  return changed;
}

}  // namespace minemap::feasible
