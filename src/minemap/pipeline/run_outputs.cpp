#include "minemap/pipeline/run_outputs.hpp"

#include <spdlog/spdlog.h>

#include <fstream>

#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/ply.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/occupancy/octomap_interop.hpp"
#include "minemap/pipeline/feasible_stage.hpp"
#include "minemap/pipeline/map_images.hpp"

namespace minemap::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

std::vector<fs::path> run_outputs() {
  return {"trajectory.txt", "keyframes.txt", "dense.ply", "map.mmap",
          "map.bt",         "timings.json",  "run.json",  "report.html",
          "feasible",       "stereo-depth",  "checkpoint"};
}

void prepare_run_folder(const fs::path& out, bool force) {
  if (fs::exists(out) && !fs::is_directory(out)) {
    throw InputError(out.string() + ": exists and is not a folder");
  }
  if (fs::exists(out) && !fs::is_empty(out)) {
    if (!force) {
      throw InputError(out.string() +
                       ": folder is not empty (an earlier run?); --force replaces a run's files");
    }
    for (const fs::path& name : run_outputs()) fs::remove_all(out / name);
  }
  io::ensure_directory(out);
}

namespace {

json timings_json(const std::vector<report::StageTiming>& timings) {
  json j = json::object();
  for (const report::StageTiming& t : timings) {
    j[t.stage] = {{"total_s", t.total_s}};
    if (t.calls > 0) {
      j[t.stage]["calls"] = t.calls;
      j[t.stage]["median_ms"] = t.median_ms;
      j[t.stage]["p95_ms"] = t.p95_ms;
      j[t.stage]["max_ms"] = t.max_ms;
    }
  }
  return j;
}

double recording_duration(const io::RgbdRecording& dataset, std::size_t frames) {
  if (frames < 2) return 0.0;
  const double rate =
      (dataset.timestamp(frames - 1) - dataset.timestamp(0)) / static_cast<double>(frames - 1);
  return dataset.timestamp(frames - 1) - dataset.timestamp(0) + rate;
}

json slam_json(const RunInputs& in, const RunProducts& p) {
  std::size_t tracked = 0, relocalized = 0, refused = 0;
  for (const slam::FrameReport& r : p.slam.reports()) {
    tracked += r.state == slam::TrackingState::kTracked;
    relocalized += r.state == slam::TrackingState::kRelocalized;
    refused += static_cast<std::size_t>(r.relocalizations_refused);
  }
  const slam::MappingStageSummary m = slam::summarize_mapping_stage(p.slam);
  return {{"frames", in.frames},
          {"frames_with_pose", p.trajectory.size()},
          {"tracked", tracked},
          {"relocalized", relocalized},
          {"relocalizations_refused", refused},
          {"lost", p.lost},
          {"dropped_realtime", in.dropped},
          {"keyframes", p.slam.map().keyframes().size()},
          {"map_points", p.slam.map().points().size()},
          {"threaded", p.slam.threaded()},
          {"keyframes_declined", m.keyframes_declined},
          {"median_mapping_ms", m.median_mapping_ms}};
}

json map_json(const occupancy::OccupancyMap& map, const PoseFollowingMap& follow,
              const PointCloud& dense, double bt_seconds) {
  const occupancy::MapStats s = map.stats();
  const RebuildStats& r = follow.total_rebuilds();
  const double cloud_bytes = static_cast<double>(dense.size()) * (3 * sizeof(float) + 3);
  return {{"resolution_m", map.resolution()},
          {"free_voxels", s.free_voxels},
          {"occupied_voxels", s.occupied_voxels},
          {"memory_bytes", s.memory_bytes},
          {"dense_points", dense.size()},
          {"dense_cloud_bytes", cloud_bytes},
          {"octree_to_cloud_memory", cloud_bytes > 0 ? s.memory_bytes / cloud_bytes : 0.0},
          {"frames_integrated", follow.frames_integrated()},
          {"integration_seconds", follow.integration_seconds()},
          {"bt_write_seconds", bt_seconds},
          {"stored_depth_bytes", follow.stored_bytes()},
          {"rebuilds",
           {{"keyframes_moved", r.keyframes_moved},
            {"frames_reintegrated", r.frames_reintegrated},
            {"blocks_replaced", r.blocks_replaced},
            {"seconds", r.seconds}}}};
}

}  // namespace

RunResult write_run_outputs(const RunInputs& in, const RunProducts& p, StageTimer& timer) {
  const fs::path& out = in.config.out;
  if (p.trajectory.empty()) {
    throw InputError(in.config.dataset.string() +
                     ": no frame was tracked (too few features with depth to start the map)");
  }
  io::write_tum_trajectory(out / "trajectory.txt", p.trajectory);
  io::write_tum_trajectory(out / "keyframes.txt", p.keyframes);
  const PointCloud dense = timer.time("dense assembly", [&] { return p.dense.assemble(p.poses); });
  io::write_ply(out / "dense.ply", dense);
  const occupancy::OccupancyMap& map = p.occupancy.map();
  occupancy::save_map(out / "map.mmap", map);
  const auto bt_start = StageTimer::Clock::now();
  occupancy::write_octomap_bt(out / "map.bt", map);
  const double bt_s = std::chrono::duration<double>(StageTimer::Clock::now() - bt_start).count();

  // The recording's span the run went through: in real time that includes the frames it was
  // too late for, so that a run that drops frames does not look slower than one that keeps up.
  const double duration = recording_duration(in.dataset, in.frames + in.dropped);
  json summary = {{"dataset", in.config.dataset.string()},
                  {"frames", in.frames},
                  {"recording_seconds", duration},
                  {"wall_seconds", in.wall_s},
                  {"realtime", in.config.realtime},
                  {"resumes", in.resumes},
                  {"real_time_factor", in.wall_s > 0 ? duration / in.wall_s : 0.0},
                  {"slam", slam_json(in, p)},
                  {"map", map_json(map, p.occupancy, dense, bt_s)},
                  {"occupancy_updates_deferred", p.occupancy_deferred},
                  {"stages_run", {"depth filters", "slam", "dense clouds", "occupancy"}},
                  {"stages_skipped", json::array()}};
  if (in.config.check_map) {
    const occupancy::OccupancyMap scratch = p.occupancy.rebuild_from_scratch(p.poses);
    summary["map"]["agreement_with_scratch"] = map_agreement(map, scratch);
  }
  std::optional<TrajectoryScores> scores;
  if (!in.truth.groundtruth.empty()) {
    scores = timer.time("evaluation", [&] {
      TrajectoryScores s = score_trajectory(in.truth.groundtruth, p.trajectory);
      s.json["dense"] = score_dense(in.truth, p.dense, dense);
      s.json["occupancy"] = score_map(in.truth, map);
      return s;
    });
    summary["evaluation"] = scores->json;
  }
  std::vector<feasible::PathPose> path;
  if (in.config.vehicle) {
    FeasibleStageResult feasible = timer.time("feasible", [&] {
      return run_feasible_stage(map, in.truth.has_world() ? &in.truth.roadway->world : nullptr,
                                p.trajectory, {*in.config.vehicle, in.config.domain, 2},
                                out / "feasible");
    });
    summary["feasible"] = feasible.report;
    summary["stages_run"].push_back("feasible");
    path = std::move(feasible.path);
  } else {
    summary["stages_skipped"].push_back("feasible (no --vehicle given)");
  }
  const std::vector<report::StageTiming> timings = timer.summary();
  summary["timings"] = timings_json(timings);
  io::write_text_atomically(out / "timings.json", summary["timings"].dump(2) + "\n");
  io::write_text_atomically(out / "run.json", summary.dump(2) + "\n");
  if (in.config.write_report) {
    report::write_run_report(
        out / "report.html",
        build_report(in, p, summary, scores ? &*scores : nullptr, dense, map, path, timings));
  }
  spdlog::info("run: {} frames in {:.1f} s (real-time factor {:.2f}) -> {}", in.frames, in.wall_s,
               summary["real_time_factor"].get<double>(), out.string());
  return {summary, p.trajectory, in.frames, p.trajectory.size(), in.dropped};
}

}  // namespace minemap::pipeline
