#include "minemap/pipeline/checkpoint.hpp"

#include <cstdio>
#include <fstream>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"

namespace minemap::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kStateFile = "run-state.json";
constexpr int kVersion = 1;

json pose_json(const Rigid3d& pose) {
  const Eigen::Quaterniond& q = pose.rotation();
  const Eigen::Vector3d& t = pose.translation();
  return {{"t", {t.x(), t.y(), t.z()}}, {"q_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
}

Rigid3d pose_of(const json& j) {
  const json& t = j.at("t");
  const json& q = j.at("q_xyzw");
  return Rigid3d(
      Eigen::Quaterniond(q.at(3).get<double>(), q.at(0).get<double>(), q.at(1).get<double>(),
                         q.at(2).get<double>())
          .normalized(),
      Eigen::Vector3d(t.at(0).get<double>(), t.at(1).get<double>(), t.at(2).get<double>()));
}

std::string slam_file_name(std::size_t frames) {
  char name[40];
  std::snprintf(name, sizeof(name), "slam-%06zu.slam", frames);
  return name;
}

}  // namespace

fs::path checkpoint_folder(const fs::path& run_out) { return run_out / "checkpoint"; }

void write_checkpoint(const fs::path& run_out, const RunCheckpoint& c,
                      const slam::SlamState& slam) {
  const fs::path dir = checkpoint_folder(run_out);
  io::ensure_directory(dir);
  const std::string name = slam_file_name(c.frames_done);
  slam::write_slam_file(dir / name, slam);
  json j = {{"version", kVersion},
            {"slam_file", name},
            {"slam_file_bytes", fs::file_size(dir / name)},
            {"fingerprint", c.fingerprint},
            {"frames_done", c.frames_done},
            {"wall_seconds", c.wall_s},
            {"resumes", c.resumes},
            {"timer", c.timer}};
  if (c.world_from_slam) j["world_from_slam"] = pose_json(*c.world_from_slam);
  io::write_text_atomically(dir / kStateFile, j.dump(1) + "\n");
  // Earlier checkpoints' SLAM files (and an unfinished one's) are no longer named.
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    const std::string file = e.path().filename().string();
    if (file != name && file.starts_with("slam-") && file.ends_with(".slam")) {
      std::error_code ignored;
      fs::remove(e.path(), ignored);
    }
  }
}

LoadedCheckpoint read_checkpoint(const fs::path& run_out) {
  const fs::path file = checkpoint_folder(run_out) / kStateFile;
  if (!fs::exists(file)) {
    throw InputError(file.string() + ": no checkpoint to resume from" +
                     (fs::exists(run_out / "run.json")
                          ? " (the run in this folder finished: run.json)"
                          : " (the run stopped before its first checkpoint)"));
  }
  LoadedCheckpoint loaded;
  std::string slam_file;
  try {
    std::ifstream in(file);
    const json j = json::parse(in);
    if (j.at("version").get<int>() != kVersion) {
      throw InputError(file.string() + ": checkpoint version " +
                       std::to_string(j.at("version").get<int>()) + ", this minemap reads " +
                       std::to_string(kVersion));
    }
    RunCheckpoint& c = loaded.run;
    c.fingerprint = j.at("fingerprint");
    c.frames_done = j.at("frames_done").get<std::size_t>();
    c.wall_s = j.at("wall_seconds").get<double>();
    c.resumes = j.at("resumes").get<int>();
    c.timer = j.at("timer");
    if (j.contains("world_from_slam")) c.world_from_slam = pose_of(j.at("world_from_slam"));
    slam_file = j.at("slam_file").get<std::string>();
    if (slam_file.find('/') != std::string::npos || slam_file != fs::path(slam_file).filename()) {
      throw InputError(file.string() + ": slam_file '" + slam_file + "' is not a file name");
    }
    const fs::path slam_path = checkpoint_folder(run_out) / slam_file;
    if (!fs::exists(slam_path) || fs::file_size(slam_path) != j.at("slam_file_bytes")) {
      throw InputError(file.string() + ": its SLAM file " + slam_path.string() +
                       " is missing or not the one it names");
    }
  } catch (const json::exception& e) {
    throw InputError(file.string() + ": damaged checkpoint (" + e.what() + ")");
  }
  loaded.slam = slam::read_slam_file(checkpoint_folder(run_out) / slam_file);
  if (loaded.slam.reports.size() != loaded.run.frames_done) {
    throw InputError(file.string() + ": " + std::to_string(loaded.run.frames_done) +
                     " frames done, but its SLAM file holds " +
                     std::to_string(loaded.slam.reports.size()));
  }
  return loaded;
}

void check_fingerprint(const fs::path& run_out, const json& saved, const json& wanted) {
  for (const auto& [key, value] : wanted.items()) {
    if (!saved.contains(key) || saved.at(key) != value) {
      throw InputError(
          (checkpoint_folder(run_out) / kStateFile).string() + ": the run was made with " + key +
          " = " + (saved.contains(key) ? saved.at(key).dump() : "(none)") + ", this one asks for " +
          value.dump() + " (--resume goes on with the interrupted run's inputs and options)");
    }
  }
}

}  // namespace minemap::pipeline
