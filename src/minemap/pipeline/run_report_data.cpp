// What the run's report shows, gathered from its products (the page itself is report/).

#include <fmt/format.h>

#include <fstream>

#include "minemap/cloud/voxel_filter.hpp"
#include "minemap/pipeline/map_images.hpp"
#include "minemap/pipeline/run_outputs.hpp"

namespace minemap::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string fixed(double v, int digits) { return fmt::format("{:.{}f}", v, digits); }

std::vector<unsigned char> read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void add_facts(report::RunReport& r, const json& s) {
  r.facts.emplace_back("frames", std::to_string(s["frames"].get<std::size_t>()));
  r.facts.emplace_back("tracked", std::to_string(s["slam"]["frames_with_pose"].get<std::size_t>()));
  r.facts.emplace_back("keyframes", std::to_string(s["slam"]["keyframes"].get<std::size_t>()));
  r.facts.emplace_back("real-time factor", fixed(s["real_time_factor"].get<double>(), 2));
  if (s.contains("evaluation")) {
    r.facts.emplace_back("APE (SE(3)) m",
                         fixed(s["evaluation"]["ape_se3_m"]["rmse"].get<double>(), 3));
    const json& dense = s["evaluation"]["dense"];
    if (dense.is_object()) {
      r.facts.emplace_back("dense accuracy m", fixed(dense["accuracy_mean_m"].get<double>(), 3));
      r.facts.emplace_back("completeness",
                           fixed(100.0 * dense["completeness"].get<double>(), 1) + " %");
    }
    const json& occ = s["evaluation"]["occupancy"];
    if (occ.is_object()) {
      r.facts.emplace_back("free voxels in rock",
                           std::to_string(occ["free_in_solid"].get<std::uint64_t>()));
    }
  }
  if (s.contains("feasible")) {
    const json& f = s["feasible"];
    r.facts.emplace_back("feasible area m²", fixed(f["vehicle_feasible_area_m2"].get<double>(), 1));
    if (f.contains("false_feasible")) {
      r.facts.emplace_back("false feasible poses",
                           std::to_string(f["false_feasible"].get<std::uint64_t>()));
    }
    if (f["path"].contains("length_m")) {
      r.facts.emplace_back("path m", fixed(f["path"]["length_m"].get<double>(), 2));
    }
  }
}

report::Table seed_table(const json& s) {
  const json& m = s["map"];
  report::Table t;
  t.title = "Dense cloud and occupancy octree (the seed's tables)";
  t.header = {"figure", "value"};
  t.rows = {
      {"dense points (0.05 m voxel filter)", std::to_string(m["dense_points"].get<std::size_t>())},
      {"dense cloud memory MB", fixed(m["dense_cloud_bytes"].get<double>() / 1e6, 2)},
      {"octree memory MB", fixed(m["memory_bytes"].get<double>() / 1e6, 2)},
      {"octree / cloud memory", fixed(m["octree_to_cloud_memory"].get<double>(), 2)},
      {"octree resolution m", fixed(m["resolution_m"].get<double>(), 3)},
      {"free voxels", std::to_string(m["free_voxels"].get<std::uint64_t>())},
      {"occupied voxels", std::to_string(m["occupied_voxels"].get<std::uint64_t>())},
      {"frames integrated", std::to_string(m["frames_integrated"].get<std::size_t>())},
      {"integration s (all frames)", fixed(m["integration_seconds"].get<double>(), 2)},
      {"map rebuilt after pose changes: frames re-integrated",
       std::to_string(m["rebuilds"]["frames_reintegrated"].get<std::size_t>())},
      {"conversion to OctoMap .bt s", fixed(m["bt_write_seconds"].get<double>(), 3)}};
  return t;
}

report::Table evaluation_table(const json& e) {
  report::Table t;
  t.title = "Evaluation against ground truth";
  t.header = {"figure", "rmse", "mean", "median", "max"};
  for (const char* key :
       {"ape_se3_m", "ape_from_start_pose_m", "rpe_1m_translation_m", "rpe_1m_rotation_deg"}) {
    if (!e.contains(key) || !e[key].contains("rmse")) continue;
    const json& v = e[key];
    t.rows.push_back({key, fixed(v["rmse"].get<double>(), 4), fixed(v["mean"].get<double>(), 4),
                      fixed(v["median"].get<double>(), 4), fixed(v["max"].get<double>(), 4)});
  }
  t.note =
      "APE as evo's evo_ape (translation part; SE(3) Umeyama alignment, or none: the map "
      "starts from the true start pose); RPE over 1 m of path, all pairs, as evo_rpe.";
  return t;
}

// Occupied voxel centres below the cut (the roof would hide the roadway from above).
std::vector<Eigen::Vector3f> occupied_centres(const occupancy::OccupancyMap& map, double below_z) {
  std::vector<Eigen::Vector3f> centres;
  for (const occupancy::Leaf& leaf : map.leaves(occupancy::VoxelState::kOccupied)) {
    const Eigen::Vector3d c = leaf.center(map.resolution());
    if (leaf.level == 0 && c.z() < below_z) centres.push_back(c.cast<float>());
  }
  return centres;
}

PointCloud below(const PointCloud& cloud, double z) {
  PointCloud out;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.points[i].z() >= z) continue;
    out.points.push_back(cloud.points[i]);
    if (cloud.has_colors()) out.colors.push_back(cloud.colors[i]);
  }
  return out;
}

}  // namespace

report::RunReport build_report(const RunInputs& in, const RunProducts& p, const json& summary,
                               const TrajectoryScores* scores, const PointCloud& dense,
                               const occupancy::OccupancyMap& map,
                               const std::vector<feasible::PathPose>& path,
                               const std::vector<report::StageTiming>& timings) {
  report::RunReport r;
  r.title = "minemap run: " + in.config.dataset.filename().string();
  add_facts(r, summary);
  for (const auto& skipped : summary["stages_skipped"]) {
    r.warnings.push_back("stage skipped: " + skipped.get<std::string>());
  }
  if (in.dropped > 0) {
    r.warnings.push_back(std::to_string(in.dropped) + " frames dropped: the run fell behind");
  }
  r.estimate = p.trajectory;
  r.groundtruth = in.truth.groundtruth;
  if (scores) r.ape_over_time = scores->ape_over_time;
  r.timings = timings;
  r.tables.push_back(seed_table(summary));
  if (summary.contains("evaluation")) r.tables.push_back(evaluation_table(summary["evaluation"]));

  const Eigen::AlignedBox2d extent = map_extent(map);
  const double camera_z =
      p.trajectory.empty() ? 1.0 : p.trajectory.front().world_from_camera.translation().z();
  for (double dz : {0.0, -0.6}) {
    const double z = camera_z + dz;
    r.images.push_back({fmt::format("Occupancy slice at z = {:.2f} m", z),
                        "free light, occupied dark, unknown grey; the camera's path in blue",
                        png_bytes(render_occupancy_slice(map, z, extent, p.trajectory,
                                                         fmt::format("z = {:.2f} m", z)))});
  }
  const fs::path feasible_png = in.config.out / "feasible" / "feasible.png";
  if (fs::exists(feasible_png)) {
    r.images.push_back({"Feasible domain: " + in.config.vehicle->name,
                        "where the vehicle fits (any heading), each cell's reason when it does "
                        "not, and the planned path",
                        read_bytes(feasible_png)});
  }
  // The 3D view leaves out what lies more than 1.2 m above the camera (the roof), so that
  // the roadway is seen from above; the files hold everything.
  const double cut_z = camera_z + 1.2;
  r.view_note = fmt::format(
      "Points and voxels above z = {:.2f} m (1.2 m over the camera) are left out so that the "
      "roof does not hide the roadway; dense.ply and the maps hold everything.",
      cut_z);
  r.dense_cloud = below(cloud::voxel_downsample(dense, 0.08), cut_z);
  r.occupied_voxels = occupied_centres(map, cut_z);
  r.voxel_size_m = map.resolution();
  for (const feasible::PathPose& pose : path) r.path.emplace_back(pose.x, pose.y, pose.z + 0.1);
  r.run_json = summary;
  return r;
}

}  // namespace minemap::pipeline
