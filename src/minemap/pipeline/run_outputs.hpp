#pragma once
// The files of a run: the folder check, every output written atomically, the figures of
// run.json and timings.json, and the report page.

#include "minemap/feasible/planner.hpp"
#include "minemap/io/rgbd_recording.hpp"
#include "minemap/pipeline/run.hpp"
#include "minemap/pipeline/run_evaluation.hpp"
#include "minemap/pipeline/stage_timer.hpp"

namespace minemap::pipeline {

// Refuses a path that is a file, and a non-empty folder without force; with force removes
// only run_outputs() (nothing else in the folder is touched). Creates the folder.
void prepare_run_folder(const std::filesystem::path& out, bool force);

struct RunInputs {
  const RunConfig& config;
  const RunTruth& truth;
  const io::RgbdRecording& dataset;
  std::size_t frames = 0;   // handed to the pipeline
  std::size_t dropped = 0;  // realtime: frames the run was too late for
  double wall_s = 0.0;      // the frame loop, loading included (earlier resumed parts too)
  int resumes = 0;          // --resume: how often the run was interrupted and resumed
};

struct RunProducts {
  const slam::SlamSystem& slam;
  const DenseMap& dense;
  const PoseFollowingMap& occupancy;
  Trajectory trajectory;  // world frame
  Trajectory keyframes;
  KeyframePoses poses;
  std::size_t lost = 0;
  std::vector<double> late_ms;
  std::size_t occupancy_deferred = 0;  // realtime (RunSession::occupancy_deferred)
};

// What report.html shows, gathered from the run (run_report_data.cpp).
[[nodiscard]] report::RunReport build_report(
    const RunInputs& in, const RunProducts& p, const nlohmann::json& summary,
    const TrajectoryScores* scores, const PointCloud& dense, const occupancy::OccupancyMap& map,
    const std::vector<feasible::PathPose>& path, const std::vector<report::StageTiming>& timings);

RunResult write_run_outputs(const RunInputs& inputs, const RunProducts& products,
                            StageTimer& timer);

}  // namespace minemap::pipeline
