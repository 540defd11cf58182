// `minemap run --resume`: a run killed with SIGKILL after a checkpoint leaves complete,
// readable files, and the resumed run ends with the outputs of an uninterrupted one:
// byte-identical trajectory, keyframes and dense cloud in the deterministic single-threaded
// mode, the same figures within tolerance with threaded mapping. Bad resumes are refused.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "minemap/io/binary_buffer.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/occupancy/map_file.hpp"
#include "minemap/pipeline/pose_following_map.hpp"
#include "minemap/sim/recording.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

extern char** environ;

namespace minemap::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A 150-frame recording of a 16 m roadway, once per test process.
struct Folder {
  fs::path path;
  ~Folder() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
};

const fs::path& recording() {
  static const Folder folder{[] {
    const fs::path dir = fs::temp_directory_path() / "minemap-tests" /
                         ("resume-recording-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    sim::RecordingConfig config;
    config.roadway.seed = 7;
    config.roadway.length_m = 16.0;
    config.motion.max_frames = 150;
    sim::write_recording(dir, config);
    return dir;
  }()};
  return folder.path;
}

json read_json(const fs::path& file) {
  std::ifstream in(file);
  return json::parse(in);
}

std::vector<std::string> run_arguments(const fs::path& out, bool threaded) {
  std::vector<std::string> a = {"run",   "--dataset",   recording().string(),
                                "--out", out.string(),  "--checkpoint-every",
                                "3",     "--no-report", "--check-map"};
  if (!threaded) a.push_back("--single-threaded");
  return a;
}

// Starts the CLI, waits until its checkpoint holds at least `frames` frames and kills it
// with SIGKILL. Returns the frames of the checkpoint it left.
std::size_t run_and_kill(const fs::path& out, bool threaded, std::size_t frames) {
  std::vector<std::string> args = run_arguments(out, threaded);
  args.insert(args.begin(), MINEMAP_CLI_PATH);
  std::vector<char*> argv;
  for (std::string& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  const std::string log = (out.parent_path() / (out.filename().string() + ".log")).string();
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  const fs::path state = out / "checkpoint" / "run-state.json";
  std::size_t done = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(10);
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      ADD_FAILURE() << "the run ended before it was killed";
      return 0;
    }
    if (fs::exists(state)) {
      done = read_json(state)["frames_done"].get<std::size_t>();  // written atomically
      if (done >= frames) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status));
  return read_json(state)["frames_done"].get<std::size_t>();
}

std::string quoted(const std::vector<std::string>& args) {
  std::string line;
  for (const std::string& a : args) line += "'" + a + "' ";
  return line;
}

struct Runs {
  fs::path whole, resumed;
  std::size_t checkpoint_frames = 0;
};

// An uninterrupted run and one killed after `frames` frames, then resumed.
Runs whole_and_resumed(const std::string& name, bool threaded, std::size_t frames) {
  Runs r{test::scratch_dir() / (name + "-whole"), test::scratch_dir() / (name + "-resumed")};
  const test::CliResult whole = test::run_cli(quoted(run_arguments(r.whole, threaded)));
  EXPECT_EQ(whole.exit_code, 0) << whole.output;
  EXPECT_FALSE(fs::exists(r.whole / "checkpoint")) << "a finished run keeps no checkpoint";
  r.checkpoint_frames = run_and_kill(r.resumed, threaded, frames);
  EXPECT_GE(r.checkpoint_frames, frames);
  // What the killed run left is complete and readable: its checkpoint's trajectory so far.
  const Trajectory partial = io::read_tum_trajectory(r.resumed / "trajectory.txt");
  EXPECT_GT(partial.size(), frames / 2);
  EXPECT_LE(partial.size(), r.checkpoint_frames);
  EXPECT_FALSE(fs::exists(r.resumed / "run.json"));
  std::vector<std::string> again = run_arguments(r.resumed, threaded);
  again.push_back("--resume");
  const test::CliResult resumed = test::run_cli(quoted(again));
  EXPECT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("replayed"), std::string::npos) << resumed.output;
  EXPECT_FALSE(fs::exists(r.resumed / "checkpoint"));
  return r;
}

double agreement(const fs::path& a, const fs::path& b) {
  return map_agreement(occupancy::load_map(a / "map.mmap"), occupancy::load_map(b / "map.mmap"));
}

TEST(RunResume, SingleThreadedResumeAfterSigkillEqualsTheUninterruptedRun) {
  const Runs r = whole_and_resumed("single", false, 60);
  for (const char* file : {"trajectory.txt", "keyframes.txt", "dense.ply"}) {
    EXPECT_EQ(io::read_file_bytes(r.whole / file), io::read_file_bytes(r.resumed / file)) << file;
  }
  // The occupancy map was built in another order of re-placements: the same voxels' states.
  EXPECT_GE(agreement(r.whole, r.resumed), 0.999);
  const json a = read_json(r.whole / "run.json"), b = read_json(r.resumed / "run.json");
  EXPECT_EQ(b["resumes"], 1);
  EXPECT_EQ(a["frames"], b["frames"]);
  EXPECT_EQ(a["evaluation"]["ape_se3_m"]["rmse"], b["evaluation"]["ape_se3_m"]["rmse"]);
  EXPECT_GE(b["map"]["agreement_with_scratch"].get<double>(), 0.999);
  EXPECT_TRUE(b["timings"].contains("resume replay"));
}

TEST(RunResume, ThreadedResumeAfterSigkillEndsWithinTheRunsTolerance) {
  const Runs r = whole_and_resumed("threaded", true, 60);
  const json a = read_json(r.whole / "run.json"), b = read_json(r.resumed / "run.json");
  EXPECT_EQ(b["resumes"], 1);
  EXPECT_EQ(a["slam"]["frames_with_pose"], b["slam"]["frames_with_pose"]);
  const double ape_a = a["evaluation"]["ape_se3_m"]["rmse"].get<double>();
  const double ape_b = b["evaluation"]["ape_se3_m"]["rmse"].get<double>();
  EXPECT_LT(std::abs(ape_a - ape_b), 0.02) << ape_a << " " << ape_b;
  EXPECT_LT(ape_b, 0.08);
  EXPECT_GE(b["map"]["agreement_with_scratch"].get<double>(), 0.999);
  EXPECT_GE(agreement(r.whole, r.resumed), 0.95);
}

TEST(RunResume, BadResumesAreRefusedAndLeaveTheFolderAsItWas) {
  const fs::path out = test::scratch_dir() / "bad";
  // Nothing to resume.
  std::vector<std::string> args = run_arguments(out, false);
  args.push_back("--resume");
  test::CliResult r = test::run_cli(quoted(args));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("no checkpoint"), std::string::npos) << r.output;
  // Another option than the interrupted run's.
  (void)run_and_kill(out, false, 30);
  const auto state_time = fs::last_write_time(out / "checkpoint" / "run-state.json");
  std::vector<std::string> other = args;
  other.insert(other.end(), {"--occupancy-every", "2"});
  r = test::run_cli(quoted(other));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("occupancy_every"), std::string::npos) << r.output;
  // --force would delete the checkpoint: not with --resume (a usage error).
  other = args;
  other.push_back("--force");
  EXPECT_EQ(test::run_cli(quoted(other)).exit_code, 2);
  other = args;
  other.push_back("--realtime");
  r = test::run_cli(quoted(other));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  // A damaged state file.
  const fs::path state = out / "checkpoint" / "run-state.json";
  EXPECT_EQ(fs::last_write_time(state), state_time);
  { std::ofstream(state, std::ios::trunc) << "{\"version\": 1, \"frames"; }
  r = test::run_cli(quoted(args));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("run-state.json"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace minemap::pipeline
