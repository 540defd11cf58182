#include "minemap/pipeline/pose_following_map.hpp"

#include <chrono>
#include <cmath>
#include <cstring>
#include <set>

#include "minemap/core/error.hpp"
#include "minemap/io/lzf.hpp"

namespace minemap::pipeline {

namespace {

constexpr double kDepthUnitM = 0.0002;
constexpr double kMaxStoredDepthM = 65535 * kDepthUnitM;

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

bool moved(const Rigid3d& a, const Rigid3d& b, double max_m, double max_deg) {
  const Rigid3d delta = a.inverse() * b;
  const double angle_deg = Eigen::AngleAxisd(delta.rotation()).angle() * 180.0 / M_PI;
  return delta.translation().norm() > max_m || angle_deg > max_deg;
}

PoseFollowingConfig validated(PoseFollowingConfig config) {
  config.occupancy.validate();
  const double range = config.occupancy.max_range_m;
  if (!(range > 0.0 && range <= 13.0)) {
    throw InputError("pose-following map: occupancy max_range_m must lie in (0, 13] m, got " +
                     std::to_string(range));
  }
  if (config.depth_stride < 1 || config.depth_stride > 8) {
    throw InputError("pose-following map: depth_stride must lie in [1, 8], got " +
                     std::to_string(config.depth_stride));
  }
  if (config.settle_keyframes < 0) {
    throw InputError("pose-following map: settle_keyframes must not be negative");
  }
  return config;
}

}  // namespace

double map_agreement(const occupancy::OccupancyMap& a, const occupancy::OccupancyMap& b) {
  std::uint64_t same = 0, total = 0;
  a.for_each_known_voxel([&](const occupancy::VoxelKey& k, float) {
    ++total;
    same += a.state(k) == b.state(k);
  });
  b.for_each_known_voxel([&](const occupancy::VoxelKey& k, float) {
    if (occupancy::is_known(a.log_odds(k))) return;  // counted above
    ++total;
    same += a.state(k) == b.state(k);
  });
  return total == 0 ? 1.0 : static_cast<double>(same) / static_cast<double>(total);
}

PinholeCamera subsampled_camera(const PinholeCamera& camera, int stride) {
  PinholeCamera c = camera;
  c.width = (camera.width + stride - 1) / stride;
  c.height = (camera.height + stride - 1) / stride;
  c.fx = camera.fx / stride;
  c.fy = camera.fy / stride;
  c.cx = camera.cx / stride;
  c.cy = camera.cy / stride;
  return c;
}

cv::Mat subsample(const cv::Mat& image, int stride) {
  if (stride == 1) return image.clone();
  cv::Mat out((image.rows + stride - 1) / stride, (image.cols + stride - 1) / stride, image.type());
  const std::size_t bytes = image.elemSize();
  for (int v = 0; v < out.rows; ++v) {
    for (int u = 0; u < out.cols; ++u) {
      std::memcpy(out.ptr(v, u), image.ptr(v * stride, u * stride), bytes);
    }
  }
  return out;
}

PoseFollowingMap::PoseFollowingMap(const PinholeCamera& camera, PoseFollowingConfig config)
    : camera_(subsampled_camera(camera, validated(config).depth_stride)),
      rays_(camera_),
      config_(config),
      map_(config.occupancy) {}

void PoseFollowingMap::add_frame(const cv::Mat& depth_m, std::int64_t keyframe,
                                 const Rigid3d& keyframe_from_camera) {
  if (depth_m.type() != CV_32FC1) throw InputError("pose-following map: depth must be CV_32FC1");
  const cv::Mat small = subsample(depth_m, config_.depth_stride);
  if (small.cols != camera_.width || small.rows != camera_.height) {
    throw InputError("pose-following map: depth image is " + std::to_string(depth_m.cols) + "x" +
                     std::to_string(depth_m.rows) + ", not the camera's size");
  }
  std::vector<std::uint16_t> units(small.total());
  float max_depth = 0.0f;
  for (int v = 0; v < small.rows; ++v) {
    const float* row = small.ptr<float>(v);
    for (int u = 0; u < small.cols; ++u) {
      const float d = row[u];
      std::uint16_t q = 0;
      if (std::isfinite(d) && d > 0.0f) {
        q = d >= kMaxStoredDepthM ? 65535
                                  : static_cast<std::uint16_t>(std::lround(d / kDepthUnitM));
        max_depth = std::max(max_depth, static_cast<float>(q * kDepthUnitM));
      }
      units[static_cast<std::size_t>(v) * static_cast<std::size_t>(small.cols) +
            static_cast<std::size_t>(u)] = q;
    }
  }
  StoredFrame frame;
  frame.depth_lzf = io::lzf_compress(std::span<const unsigned char>(
      reinterpret_cast<const unsigned char*>(units.data()), units.size() * sizeof(std::uint16_t)));
  frame.max_depth_m = max_depth;
  frame.keyframe = keyframe;
  frame.keyframe_from_camera = keyframe_from_camera;
  frames_.push_back(std::move(frame));
}

cv::Mat PoseFollowingMap::depth_of(const StoredFrame& frame) const {
  const std::vector<unsigned char> bytes = io::lzf_decompress(
      frame.depth_lzf, static_cast<std::size_t>(camera_.width) *
                           static_cast<std::size_t>(camera_.height) * sizeof(std::uint16_t));
  cv::Mat depth(camera_.height, camera_.width, CV_32FC1);
  const auto* units = reinterpret_cast<const std::uint16_t*>(bytes.data());
  float* out = depth.ptr<float>(0);
  for (std::size_t i = 0; i < depth.total(); ++i) {
    out[i] = static_cast<float>(units[i] * kDepthUnitM);
  }
  return depth;
}

Eigen::AlignedBox3d PoseFollowingMap::reach(const StoredFrame& frame,
                                            const Rigid3d& world_from_camera) const {
  // Every ray lies in the pyramid of the image border out to the farthest depth (or the
  // range, where the ray is cut); the border's corners and midpoints (distortion bends
  // it), and two voxels of margin for the traversal's rounding.
  const double z =
      std::max(1e-3, std::min<double>(frame.max_depth_m, config_.occupancy.max_range_m));
  const double w = camera_.width - 0.5, h = camera_.height - 0.5;
  Eigen::AlignedBox3d box;
  box.extend(world_from_camera.translation());
  for (const Eigen::Vector2d& pixel :
       {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(w, -0.5), Eigen::Vector2d(-0.5, h),
        Eigen::Vector2d(w, h), Eigen::Vector2d(w / 2, -0.5), Eigen::Vector2d(w / 2, h),
        Eigen::Vector2d(-0.5, h / 2), Eigen::Vector2d(w, h / 2)}) {
    box.extend(world_from_camera * (camera_.ray(pixel) * z));
  }
  const double margin = 2.0 * config_.occupancy.resolution_m;
  box.min().array() -= margin;
  box.max().array() += margin;
  return box;
}

void PoseFollowingMap::integrate(occupancy::OccupancyMap& into, const StoredFrame& frame,
                                 const Rigid3d& world_from_camera) const {
  into.integrate_depth(depth_of(frame), rays_, world_from_camera);
}

std::size_t PoseFollowingMap::stored_bytes() const {
  std::size_t bytes = 0;
  for (const StoredFrame& f : frames_) bytes += f.depth_lzf.capacity() + sizeof(StoredFrame);
  return bytes;
}

void PoseFollowingMap::place_settled(const KeyframePoses& poses,
                                     std::optional<std::int64_t> newest_keyframe,
                                     std::size_t budget) {
  const auto start = Clock::now();
  for (std::size_t placed_now = 0; integrated_ < frames_.size(); ++placed_now) {
    if (budget > 0 && placed_now == budget) break;
    StoredFrame& frame = frames_[integrated_];
    if (newest_keyframe &&
        frame.keyframe + static_cast<std::int64_t>(config_.settle_keyframes) > *newest_keyframe) {
      break;
    }
    const std::optional<Rigid3d> world_from_keyframe = poses(frame.keyframe);
    if (!world_from_keyframe) {
      throw InputError("pose-following map: keyframe " + std::to_string(frame.keyframe) +
                       " is unknown to the SLAM map");
    }
    const auto placed = placed_keyframes_.find(frame.keyframe);
    // The frames of one keyframe are placed with one keyframe pose, so that the keyframe's
    // movement is checked once for all of them.
    const Rigid3d keyframe_pose =
        placed != placed_keyframes_.end() ? placed->second : *world_from_keyframe;
    placed_keyframes_.emplace(frame.keyframe, keyframe_pose);
    frame.placed_world_from_camera = keyframe_pose * frame.keyframe_from_camera;
    integrate(map_, frame, *frame.placed_world_from_camera);
    ++integrated_;
  }
  integration_seconds_ += seconds_since(start);
}

std::optional<PoseFollowingMap::Rebuild> PoseFollowingMap::start_rebuild(const KeyframePoses& poses,
                                                                         double max_m,
                                                                         double max_deg) {
  const auto start = Clock::now();
  std::set<std::int64_t> moved_keyframes;
  for (auto& [id, placed] : placed_keyframes_) {
    const std::optional<Rigid3d> now = poses(id);
    if (now && moved(placed, *now, max_m, max_deg)) {
      moved_keyframes.insert(id);
      placed = *now;
    }
  }
  if (moved_keyframes.empty()) return std::nullopt;
  Rebuild rebuild{{}, {}, 0, occupancy::OccupancyMap(scratch_config()), {}};
  rebuild.stats.keyframes_moved = moved_keyframes.size();
  // The region to rebuild: the reach of every moved frame, before and after.
  for (std::size_t i = 0; i < integrated_; ++i) {
    StoredFrame& frame = frames_[i];
    if (!moved_keyframes.contains(frame.keyframe)) continue;
    rebuild.region.push_back(reach(frame, *frame.placed_world_from_camera));
    frame.placed_world_from_camera =
        placed_keyframes_.at(frame.keyframe) * frame.keyframe_from_camera;
    rebuild.region.push_back(reach(frame, *frame.placed_world_from_camera));
  }
  // Every placed frame that reaches the region, to be integrated again in order.
  for (std::size_t i = 0; i < integrated_; ++i) {
    const Eigen::AlignedBox3d box = reach(frames_[i], *frames_[i].placed_world_from_camera);
    if (std::any_of(rebuild.region.begin(), rebuild.region.end(),
                    [&](const auto& r) { return r.intersects(box); })) {
      rebuild.frames.push_back(i);
    }
  }
  rebuild.stats.seconds = seconds_since(start);
  return rebuild;
}

bool PoseFollowingMap::advance(Rebuild& rebuild, std::size_t budget) const {
  const auto start = Clock::now();
  const std::size_t end =
      budget == 0 ? rebuild.frames.size() : std::min(rebuild.frames.size(), rebuild.done + budget);
  for (; rebuild.done < end; ++rebuild.done) {
    const StoredFrame& frame = frames_[rebuild.frames[rebuild.done]];
    integrate(rebuild.scratch, frame, *frame.placed_world_from_camera);
    ++rebuild.stats.frames_reintegrated;
  }
  rebuild.stats.seconds += seconds_since(start);
  return rebuild.done == rebuild.frames.size();
}

RebuildStats PoseFollowingMap::complete(Rebuild rebuild) {
  const auto start = Clock::now();
  RebuildStats& stats = rebuild.stats;
  // The region's blocks take the scratch map's values (or become unknown).
  std::set<std::tuple<int, int, int>> blocks;
  const double block_m = config_.occupancy.resolution_m * occupancy::kBlockEdge;
  for (const Eigen::AlignedBox3d& r : rebuild.region) {
    const Eigen::Vector3i lo = (r.min() / block_m).array().floor().cast<int>();
    const Eigen::Vector3i hi = (r.max() / block_m).array().floor().cast<int>();
    for (int z = lo.z(); z <= hi.z(); ++z) {
      for (int y = lo.y(); y <= hi.y(); ++y) {
        for (int x = lo.x(); x <= hi.x(); ++x) blocks.emplace(x, y, z);
      }
    }
  }
  occupancy::BlockData unknown;
  unknown.uniform.fill(occupancy::kUnknownLogOdds);
  for (const auto& [x, y, z] : blocks) {
    const occupancy::VoxelKey key{x, y, z};
    if (const auto data = rebuild.scratch.find_block_data(key)) {
      map_.set_block(*data);
      ++stats.blocks_replaced;
    } else if (map_.find_block_data(key)) {
      unknown.block = key;
      map_.set_block(unknown);
      ++stats.blocks_replaced;
    }
  }
  stats.seconds += seconds_since(start);
  total_.keyframes_moved += stats.keyframes_moved;
  total_.frames_reintegrated += stats.frames_reintegrated;
  total_.blocks_replaced += stats.blocks_replaced;
  total_.seconds += stats.seconds;
  return stats;
}

RebuildStats PoseFollowingMap::replace_moved(const KeyframePoses& poses, double max_m,
                                             double max_deg) {
  std::optional<Rebuild> rebuild = start_rebuild(poses, max_m, max_deg);
  if (!rebuild) return {};
  advance(*rebuild, 0);
  return complete(std::move(*rebuild));
}

RebuildStats PoseFollowingMap::update(const KeyframePoses& poses, std::int64_t newest_keyframe) {
  const std::size_t budget = config_.max_frames_per_update;
  if (!rebuild_)
    rebuild_ = start_rebuild(poses, config_.move_threshold_m, config_.move_threshold_deg);
  RebuildStats stats;
  if (rebuild_) {
    if (!advance(*rebuild_, budget)) return stats;  // placing waits for the swap
    stats = complete(std::move(*rebuild_));
    rebuild_.reset();
  }
  place_settled(poses, newest_keyframe, budget);
  return stats;
}

RebuildStats PoseFollowingMap::finish(const KeyframePoses& poses) {
  if (rebuild_) {
    advance(*rebuild_, 0);
    (void)complete(std::move(*rebuild_));
    rebuild_.reset();
  }
  place_settled(poses, std::nullopt, 0);
  RebuildStats stats =
      replace_moved(poses, config_.finish_threshold_m, config_.finish_threshold_deg);
  return stats;
}

// The map's configuration for scratch maps: they record no changes (map_'s own
// set_block records what the replaced blocks change).
occupancy::OccupancyConfig PoseFollowingMap::scratch_config() const {
  occupancy::OccupancyConfig config = config_.occupancy;
  config.track_changes = false;
  return config;
}

occupancy::OccupancyMap PoseFollowingMap::rebuild_from_scratch(const KeyframePoses& poses) const {
  occupancy::OccupancyMap scratch(scratch_config());
  for (const StoredFrame& frame : frames_) {
    const std::optional<Rigid3d> world_from_keyframe = poses(frame.keyframe);
    if (!world_from_keyframe) continue;
    integrate(scratch, frame, *world_from_keyframe * frame.keyframe_from_camera);
  }
  return scratch;
}

}  // namespace minemap::pipeline
