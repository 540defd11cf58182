#pragma once
// A run's checkpoint (`minemap run --resume`): what an interrupted run needs to go on from
// where it left off. In OUT/checkpoint/:
//   slam-FRAMES.slam  the SLAM system's whole state (slam/map_file.hpp), frames 0..FRAMES-1
//   run-state.json    the run's own state and the name, size and CRC-32 of that file
// Each is written atomically, the SLAM file first and run-state.json last, so that a crash at
// any moment leaves the previous checkpoint or the new one whole (an orphan SLAM file of an
// unfinished checkpoint is removed by the next one). The dense clouds and the occupancy
// frames are not stored: the recording still has them, and --resume rebuilds them from it
// with the checkpoint's anchors (pipeline/run.cpp).

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "minemap/geometry/rigid3.hpp"
#include "minemap/slam/map_file.hpp"

namespace minemap::pipeline {

struct RunCheckpoint {
  // What the run was asked to do; --resume refuses to go on with anything else.
  nlohmann::json fingerprint;
  std::size_t frames_done = 0;  // frames handed to SLAM, in recording order from the first
  std::optional<Rigid3d> world_from_slam;
  double wall_s = 0.0;   // the run's wall time up to the checkpoint (earlier resumes included)
  nlohmann::json timer;  // StageTimer::to_json()
  int resumes = 0;       // how often the run was resumed before this checkpoint
};

// The checkpoint folder of a run folder.
[[nodiscard]] std::filesystem::path checkpoint_folder(const std::filesystem::path& run_out);

// Writes both files (see above) and removes the previous checkpoint's SLAM file.
void write_checkpoint(const std::filesystem::path& run_out, const RunCheckpoint& checkpoint,
                      const slam::SlamState& slam);

struct LoadedCheckpoint {
  RunCheckpoint run;
  slam::SlamState slam;
};
// Reads the checkpoint of a run folder; InputError naming the file when there is none, it is
// damaged, or the SLAM file is not the one run-state.json names.
[[nodiscard]] LoadedCheckpoint read_checkpoint(const std::filesystem::path& run_out);

// Throws InputError naming the first key of `wanted` that differs from the checkpoint's.
void check_fingerprint(const std::filesystem::path& run_out, const nlohmann::json& saved,
                       const nlohmann::json& wanted);

}  // namespace minemap::pipeline
