#include "minemap/pipeline/live_run.hpp"

#include <spdlog/spdlog.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <future>
#include <mutex>
#include <thread>

#include "minemap/core/error.hpp"
#include "minemap/depth/filters.hpp"
#include "minemap/feasible/domain.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "minemap/pipeline/run_session.hpp"

namespace minemap::pipeline {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

OccupiedVoxels occupied_voxels(const occupancy::OccupancyMap& map) {
  OccupiedVoxels out;
  out.resolution_m = map.resolution();
  for (const occupancy::Leaf& leaf : map.leaves(occupancy::VoxelState::kOccupied)) {
    out.centres_world.push_back(leaf.center(map.resolution()).cast<float>());
  }
  return out;
}

FeasibleFloor feasible_floor(const occupancy::OccupancyMap& map, const io::VehicleConfig& vehicle,
                             const feasible::DomainConfig& config) {
  const auto start = Clock::now();
  const feasible::FeasibleDomain domain(map, vehicle, config);
  const feasible::FloorGrid& grid = domain.floor();
  FeasibleFloor out;
  out.vehicle = vehicle.name;
  out.resolution_m = grid.resolution_m;
  out.origin_x_m = grid.x0 * grid.resolution_m;
  out.origin_y_m = grid.y0 * grid.resolution_m;
  out.width = grid.nx;
  out.height = grid.ny;
  out.cells.resize(grid.cells.size());
  double floor_sum = 0.0;
  std::size_t floors = 0;
  for (std::size_t i = 0; i < grid.cells.size(); ++i) {
    const feasible::FloorCell& cell = grid.cells[i];
    const bool fits = i < domain.headings().masks.size() && domain.headings().masks[i] != 0;
    out.cells[i] = fits ? 0 : cell.status == feasible::CellStatus::kUnknown ? -1 : 100;
    if (cell.has_floor()) {
      floor_sum += cell.floor_z;
      ++floors;
    }
  }
  out.floor_z_m = floors > 0 ? floor_sum / static_cast<double>(floors) : 0.0;
  out.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

}  // namespace

struct LiveRun::State {
  State(const RunConfig& c, LiveRunConfig l, LiveCallbacks cb)
      : config(c), live(l), callbacks(std::move(cb)), filters(config.filters) {
    config.realtime = true;  // what run.json would say; frames come at the camera's pace
  }

  RunConfig config;
  LiveRunConfig live;
  LiveCallbacks callbacks;
  RunTruth truth;  // none live
  depth::DepthFilterChain filters;
  std::unique_ptr<RunSession> session;

  struct Pushed {
    io::RgbdFrame frame;
    Clock::time_point at;
  };
  struct SaveRequest {
    fs::path folder;
    std::promise<std::vector<fs::path>> done;
  };
  mutable std::mutex mutex;
  std::condition_variable changed;
  std::deque<Pushed> queue;
  std::deque<SaveRequest> saves;
  bool stop = false, finished = false;
  std::exception_ptr error;
  std::size_t pushed = 0, dropped = 0;

  // The run's thread only.
  std::size_t processed = 0, next_anchor = 0;
  std::deque<Clock::time_point> anchor_pushed;  // push time of each anchor not yet published
  Clock::time_point last_map{}, last_floor{};
  std::thread worker;

  void loop();
  void process(Pushed item);
  void publish_poses();
  void publish_maps(bool force);
  std::vector<fs::path> save_maps(const fs::path& folder) const;
};

void LiveRun::State::publish_poses() {
  const auto& anchors = session->slam().anchors();
  while (next_anchor < anchors.size()) {
    const std::optional<Rigid3d> pose = session->world_from_camera(next_anchor);
    if (!pose) return;  // threaded: its keyframe is not mapped yet
    const Clock::time_point at = anchor_pushed.front();
    anchor_pushed.pop_front();
    if (callbacks.pose) {
      callbacks.pose(
          {next_anchor, anchors[next_anchor].timestamp_s, *pose, ms_between(at, Clock::now())});
    }
    ++next_anchor;
  }
}

void LiveRun::State::publish_maps(bool force) {
  const auto now = Clock::now();
  const occupancy::OccupancyMap& map = session->occupancy().map();
  if (force || now - last_map >= std::chrono::duration<double>(live.map_period_s)) {
    last_map = now;
    if (callbacks.occupied) callbacks.occupied(occupied_voxels(map));
    if (callbacks.trajectory) callbacks.trajectory(session->trajectory());
  }
  if (callbacks.floor && config.vehicle &&
      (force || now - last_floor >= std::chrono::duration<double>(live.floor_period_s))) {
    last_floor = now;
    if (session->occupancy().frames_integrated() > 0) {
      callbacks.floor(feasible_floor(map, *config.vehicle, config.domain));
    }
  }
}

void LiveRun::State::process(Pushed item) {
  if (!session) session = std::make_unique<RunSession>(config, truth, StageTimer{});
  const auto filter_start = Clock::now();
  SourcedFrame sourced{processed, std::move(item.frame), {}, 0.0, 0.0};
  sourced.filtered_depth =
      config.filters.empty() ? sourced.frame.depth_m : filters.apply(sourced.frame.depth_m);
  sourced.filter_ms = ms_between(filter_start, Clock::now());
  sourced.late_ms = ms_between(item.at, filter_start);
  const std::size_t anchors_before = session->slam().anchors().size();
  const slam::FrameReport report = session->process(std::move(sourced));
  if (session->slam().anchors().size() > anchors_before) anchor_pushed.push_back(item.at);
  ++processed;
  publish_poses();
  if (callbacks.status) {
    std::lock_guard lock(mutex);
    callbacks.status({processed - 1, report.timestamp_s, slam::to_string(report.state),
                      session->slam().map().keyframes().size(), pushed, processed, next_anchor,
                      dropped, report.total_ms});
  }
  publish_maps(false);
}

std::vector<fs::path> LiveRun::State::save_maps(const fs::path& folder) const {
  io::ensure_directory(folder);
  if (!session) throw InputError(at_file(folder, "no frame processed yet: no map to save"));
  const occupancy::OccupancyMap& map = session->occupancy().map();
  occupancy::save_map(folder / "map.mmap", map);
  occupancy::write_octomap_bt(folder / "map.bt", map);
  io::write_tum_trajectory(folder / "trajectory.txt", session->trajectory());
  return {folder / "map.mmap", folder / "map.bt", folder / "trajectory.txt"};
}

void LiveRun::State::loop() {
  std::unique_lock lock(mutex);
  while (true) {
    changed.wait(lock, [&] { return stop || !queue.empty() || !saves.empty(); });
    if (!saves.empty()) {
      SaveRequest request = std::move(saves.front());
      saves.pop_front();
      lock.unlock();
      try {
        request.done.set_value(save_maps(request.folder));
      } catch (...) {
        request.done.set_exception(std::current_exception());
      }
      lock.lock();
      continue;
    }
    if (queue.empty()) break;  // stopped, nothing waiting
    Pushed item = std::move(queue.front());
    queue.pop_front();
    lock.unlock();
    process(std::move(item));
    lock.lock();
  }
  lock.unlock();
  if (session) {
    session->finish();
    publish_poses();
    publish_maps(true);
    spdlog::info("live: {} frames pushed, {} processed, {} with a pose, {} dropped", pushed,
                 processed, next_anchor, dropped);
  }
}

LiveRun::LiveRun(const RunConfig& config, LiveRunConfig live, LiveCallbacks callbacks)
    : state_(std::make_unique<State>(config, live, std::move(callbacks))) {
  if (config.vehicle) config.vehicle->validate();
  State& s = *state_;
  s.worker = std::thread([&s] {
    try {
      s.loop();
    } catch (...) {
      std::lock_guard lock(s.mutex);
      s.error = std::current_exception();
      s.stop = true;
      for (State::SaveRequest& r : s.saves) r.done.set_exception(s.error);
      s.saves.clear();
      spdlog::error("live: the run stopped");
    }
  });
}

LiveRun::~LiveRun() {
  try {
    finish();
  } catch (const std::exception& e) {
    spdlog::error("live: {}", e.what());
  }
}

void LiveRun::push(io::RgbdFrame frame) {
  {
    std::lock_guard lock(state_->mutex);
    if (state_->stop) return;
    ++state_->pushed;
    if (state_->queue.size() >= state_->live.capacity) {  // behind: the oldest goes
      state_->queue.pop_front();
      ++state_->dropped;
    }
    state_->queue.push_back({std::move(frame), Clock::now()});
  }
  state_->changed.notify_all();
}

std::vector<fs::path> LiveRun::save(const fs::path& folder) {
  std::future<std::vector<fs::path>> done;
  {
    std::lock_guard lock(state_->mutex);
    if (state_->error) std::rethrow_exception(state_->error);
    if (state_->finished) return state_->save_maps(folder);
    State::SaveRequest request{folder, {}};
    done = request.done.get_future();
    state_->saves.push_back(std::move(request));
  }
  state_->changed.notify_all();
  return done.get();
}

void LiveRun::finish() {
  {
    std::lock_guard lock(state_->mutex);
    if (state_->finished) return;
    state_->stop = true;
  }
  state_->changed.notify_all();
  if (state_->worker.joinable()) state_->worker.join();
  std::lock_guard lock(state_->mutex);
  state_->finished = true;
  if (state_->error) std::rethrow_exception(state_->error);
}

void LiveRun::check() const {
  std::lock_guard lock(state_->mutex);
  if (state_->error) std::rethrow_exception(state_->error);
}

}  // namespace minemap::pipeline
