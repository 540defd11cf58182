#include "minemap/pipeline/live_run.hpp"

#include <spdlog/spdlog.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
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

// The floor message of a domain; seconds: since start (the domain's update included).
FeasibleFloor feasible_floor(const feasible::FeasibleDomain& domain, Clock::time_point start) {
  const feasible::FloorGrid& grid = domain.floor();
  FeasibleFloor out;
  out.vehicle = domain.vehicle().name;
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
    // The feasible domain follows the map's changed voxels (taken at each floor or plan).
    config.occupancy.occupancy.track_changes = config.vehicle.has_value();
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
  struct Filtered {
    SourcedFrame sourced;
    Clock::time_point at;  // pushed
  };
  // Work for the run's thread between two frames (saving, planning): no frame changes the
  // session meanwhile.
  struct Job {
    std::function<void()> work;
    std::promise<void> done;
  };
  mutable std::mutex mutex;
  std::condition_variable changed;
  std::deque<Pushed> queue;       // pushed, to the filter thread
  std::deque<Filtered> filtered;  // filtered, to the run's thread
  std::deque<Job> jobs;
  bool stop = false, filters_done = false, finished = false;
  std::exception_ptr error;
  std::size_t pushed = 0, dropped = 0;

  // The filter thread only.
  tbb::task_arena arena{1};  // the filters' own, as FrameSource's loader
  std::size_t filtered_count = 0;
  // The run's thread only.
  std::size_t processed = 0, next_anchor = 0;
  std::deque<Clock::time_point> anchor_pushed;  // push time of each anchor not yet published
  Clock::time_point last_map{}, last_floor{};
  std::optional<Clock::time_point> first_processed;
  std::vector<double> latencies_ms;  // push() to pose, per pose
  std::thread filter_worker, worker;

  void filter_loop();
  void loop();
  void process(Filtered item);
  void publish_poses();
  void publish_maps(bool force);
  std::vector<fs::path> save_maps(const fs::path& folder) const;
  LivePlan plan_path(const feasible::Pose2& start, const feasible::Pose2& goal);
  const feasible::FeasibleDomain& current_domain();

  // The run's thread only: the vehicle's feasible domain, kept up to date from the occupancy
  // map's changed voxels (equal to a new build; feasible/domain.hpp) instead of rebuilt for
  // every floor and plan.
  std::optional<feasible::FeasibleDomain> domain;
};

const feasible::FeasibleDomain& LiveRun::State::current_domain() {
  const occupancy::OccupancyMap& map = session->occupancy().map();
  const std::vector<occupancy::VoxelKey> voxels = session->take_occupancy_changes();
  if (!domain) {
    domain.emplace(map, *config.vehicle, config.domain);
  } else {
    domain->update(map, voxels);
  }
  return *domain;
}

void LiveRun::State::publish_poses() {
  const auto& anchors = session->slam().anchors();
  while (next_anchor < anchors.size()) {
    const std::optional<Rigid3d> pose = session->world_from_camera(next_anchor);
    if (!pose) return;  // threaded: its keyframe is not mapped yet
    const Clock::time_point at = anchor_pushed.front();
    anchor_pushed.pop_front();
    const double latency_ms = ms_between(at, Clock::now());
    latencies_ms.push_back(latency_ms);
    if (callbacks.pose) {
      callbacks.pose({next_anchor, anchors[next_anchor].timestamp_s, *pose, latency_ms});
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
  // With a vehicle the domain is brought up to date every floor period even when no one
  // takes the floor, so that the map's record of changed voxels stays bounded.
  if (config.vehicle &&
      (force || now - last_floor >= std::chrono::duration<double>(live.floor_period_s))) {
    last_floor = now;
    if (session->occupancy().frames_integrated() > 0) {
      const auto start = Clock::now();
      const feasible::FeasibleDomain& d = current_domain();
      if (callbacks.floor) callbacks.floor(feasible_floor(d, start));
    }
  }
}

void LiveRun::State::process(Filtered item) {
  if (!session) session = std::make_unique<RunSession>(config, truth, StageTimer{});
  if (!first_processed) first_processed = Clock::now();
  SourcedFrame sourced = std::move(item.sourced);
  sourced.late_ms = ms_between(item.at, Clock::now());
  const PinholeCamera& camera = config.rig.color_camera();
  if (sourced.frame.rgb.cols != camera.width || sourced.frame.rgb.rows != camera.height) {
    throw InputError("live frame at " + std::to_string(sourced.frame.timestamp_s) + " s: is " +
                     std::to_string(sourced.frame.rgb.cols) + "x" +
                     std::to_string(sourced.frame.rgb.rows) + ", the camera is " +
                     std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  const std::size_t anchors_before = session->slam().anchors().size();
  const slam::FrameReport report = session->process(std::move(sourced));
  if (session->slam().anchors().size() > anchors_before) anchor_pushed.push_back(item.at);
  ++processed;
  publish_poses();
  if (callbacks.status) {
    LiveStatus status{processed - 1,
                      report.timestamp_s,
                      slam::to_string(report.state),
                      session->slam().map().keyframes().size(),
                      0,
                      processed,
                      next_anchor,
                      0,
                      report.total_ms};
    {
      std::lock_guard lock(mutex);
      status.pushed = pushed;
      status.dropped = dropped;
    }
    callbacks.status(status);
  }
  publish_maps(false);
}

std::vector<fs::path> LiveRun::State::save_maps(const fs::path& folder) const {
  if (!session) throw InputError(at_file(folder, "no frame processed yet: no map to save"));
  io::ensure_directory(folder);
  const occupancy::OccupancyMap& map = session->occupancy().map();
  occupancy::save_map(folder / "map.mmap", map);
  occupancy::write_octomap_bt(folder / "map.bt", map);
  io::write_tum_trajectory(folder / "trajectory.txt", session->trajectory());
  return {folder / "map.mmap", folder / "map.bt", folder / "trajectory.txt"};
}

LivePlan LiveRun::State::plan_path(const feasible::Pose2& start, const feasible::Pose2& goal) {
  if (!config.vehicle) throw InputError("plan: no vehicle configured (the node's ~vehicle)");
  if (!session) throw InputError("plan: no frame processed yet: no map to plan in");
  const feasible::PlanResult r = feasible::plan_path(current_domain().checker(), start, goal);
  LivePlan out{
      feasible::to_string(r.status), r.reason, {}, r.length_m, r.min_clearance_m, r.seconds};
  for (const feasible::PathPose& p : r.path) {
    out.poses.push_back({p.x, p.y, p.z, p.heading_rad, p.clearance_m, p.reverse});
  }
  return out;
}

// Depth filters in frame order on their own thread (overlapping with tracking, as FrameSource's
// loader); when the run's thread is behind, the oldest filtered frame goes.
void LiveRun::State::filter_loop() {
  std::unique_lock lock(mutex);
  while (true) {
    changed.wait(lock, [&] { return stop || !queue.empty(); });
    if (queue.empty()) break;  // stopped, nothing waiting
    Pushed item = std::move(queue.front());
    queue.pop_front();
    lock.unlock();
    const auto start = Clock::now();
    Filtered f{{filtered_count++, std::move(item.frame), {}, 0.0, 0.0}, item.at};
    f.sourced.filtered_depth =
        config.filters.empty()
            ? f.sourced.frame.depth_m
            : arena.execute([&] { return filters.apply(f.sourced.frame.depth_m); });
    f.sourced.filter_ms = ms_between(start, Clock::now());
    lock.lock();
    if (filtered.size() >= live.capacity) {
      filtered.pop_front();
      ++dropped;
    }
    filtered.push_back(std::move(f));
    changed.notify_all();
  }
  filters_done = true;
  changed.notify_all();
}

void LiveRun::State::loop() {
  std::unique_lock lock(mutex);
  while (true) {
    changed.wait(lock, [&] { return filters_done || !filtered.empty() || !jobs.empty(); });
    if (!jobs.empty()) {
      Job job = std::move(jobs.front());
      jobs.pop_front();
      lock.unlock();
      try {
        job.work();
        job.done.set_value();
      } catch (...) {
        job.done.set_exception(std::current_exception());
      }
      lock.lock();
      continue;
    }
    if (filtered.empty()) break;  // the filters are done, nothing waiting
    Filtered item = std::move(filtered.front());
    filtered.pop_front();
    lock.unlock();
    process(std::move(item));
    lock.lock();
  }
  lock.unlock();
  if (session) {
    session->finish();
    publish_poses();
    publish_maps(true);
    const double seconds = std::chrono::duration<double>(Clock::now() - *first_processed).count();
    std::vector<double> sorted = latencies_ms;
    std::sort(sorted.begin(), sorted.end());
    const auto at = [&](double q) {
      return sorted.empty() ? 0.0 : sorted[static_cast<std::size_t>(q * (sorted.size() - 1))];
    };
    spdlog::info(
        "live: {} frames pushed, {} processed ({:.1f} frames/s), {} with a pose, {} dropped; "
        "push to pose median {:.1f} ms, p95 {:.1f} ms",
        pushed, processed, static_cast<double>(processed) / seconds, next_anchor, dropped, at(0.5),
        at(0.95));
  }
}

LiveRun::LiveRun(const RunConfig& config, LiveRunConfig live, LiveCallbacks callbacks)
    : state_(std::make_unique<State>(config, live, std::move(callbacks))) {
  if (config.vehicle) config.vehicle->validate();
  State& s = *state_;
  const auto guarded = [&s](void (State::*body)()) {
    return [&s, body] {
      try {
        (s.*body)();
      } catch (...) {
        std::lock_guard lock(s.mutex);
        if (!s.error) s.error = std::current_exception();
        s.stop = s.filters_done = true;
        s.queue.clear();
        s.filtered.clear();
        for (State::Job& j : s.jobs) j.done.set_exception(s.error);
        s.jobs.clear();
        s.changed.notify_all();
        try {
          std::rethrow_exception(s.error);
        } catch (const std::exception& e) {
          spdlog::error("live: the run stopped: {}", e.what());
        }
      }
    };
  };
  s.filter_worker = std::thread(guarded(&State::filter_loop));
  s.worker = std::thread(guarded(&State::loop));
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

namespace {

// Runs work on the run's thread between two frames (or here, once the run has finished) and
// rethrows what it threw.
void on_run_thread(LiveRun::State& s, std::function<void()> work) {
  std::future<void> done;
  {
    std::lock_guard lock(s.mutex);
    if (s.error) std::rethrow_exception(s.error);
    if (!s.finished) {
      LiveRun::State::Job job{std::move(work), {}};
      done = job.done.get_future();
      s.jobs.push_back(std::move(job));
    }
  }
  if (!done.valid()) {
    work();
    return;
  }
  s.changed.notify_all();
  done.get();
}

}  // namespace

std::vector<fs::path> LiveRun::save(const fs::path& folder) {
  std::vector<fs::path> files;
  on_run_thread(*state_, [&] { files = state_->save_maps(folder); });
  return files;
}

LivePlan LiveRun::plan(double from_x, double from_y, double from_heading_rad, double to_x,
                       double to_y, double to_heading_rad) {
  LivePlan plan;
  on_run_thread(*state_, [&] {
    plan = state_->plan_path({from_x, from_y, from_heading_rad}, {to_x, to_y, to_heading_rad});
  });
  return plan;
}

void LiveRun::finish() {
  {
    std::lock_guard lock(state_->mutex);
    if (state_->finished) return;
    state_->stop = true;
  }
  state_->changed.notify_all();
  if (state_->filter_worker.joinable()) state_->filter_worker.join();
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
