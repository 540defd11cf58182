#pragma once
// The run's report as one self-contained HTML file (report.html): SVG plots of the
// trajectory and its error, tables, top-view images and an interactive 3D view of the
// dense cloud and the occupied voxels (three.js, inlined at build time). It works offline:
// the page makes no request of any kind.

#include <Eigen/Core>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "minemap/geometry/point_cloud.hpp"
#include "minemap/geometry/rigid3.hpp"

namespace minemap::report {

// One stage's wall time: in all, and per frame (or per call) where it runs per frame.
struct StageTiming {
  std::string stage;
  double total_s = 0.0;
  std::size_t calls = 0;  // 0: a one-off stage (no per-call figures)
  double median_ms = 0.0, p95_ms = 0.0, max_ms = 0.0;
};

struct Table {
  std::string title;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string note;  // shown under the table; may be empty
};

// An image the caller made (a top-view slice, the feasible region, a path).
struct Image {
  std::string title;
  std::string caption;
  std::vector<unsigned char> png;  // PNG bytes
};

struct RunReport {
  std::string title = "minemap run";
  std::vector<std::pair<std::string, std::string>> facts;  // key figures at the top
  std::vector<std::string> warnings;                       // shown prominently (skipped stages)

  // Trajectories in the map's world frame (z up); groundtruth empty when there is none.
  Trajectory estimate;
  Trajectory groundtruth;
  // Absolute position error over time (time stamp s, error m); empty without ground truth.
  std::vector<Eigen::Vector2d> ape_over_time;

  std::vector<StageTiming> timings;
  std::vector<Table> tables;
  std::vector<Image> images;

  // 3D view: the dense cloud (subsampled by the caller), occupied voxel centres of the
  // given edge length, and an optional planned path.
  PointCloud dense_cloud;
  std::vector<Eigen::Vector3f> occupied_voxels;
  double voxel_size_m = 0.05;
  std::vector<Eigen::Vector3d> path;
  std::string view_note;  // shown under the 3D view (what the caller left out of it)

  nlohmann::json run_json;  // run.json, shown folded at the end
};

// Writes the page atomically. Throws InputError when the file cannot be written.
void write_run_report(const std::filesystem::path& file, const RunReport& report);

}  // namespace minemap::report
