// `minemap run` end to end on a short simulated roadway (exact ground truth) and on the
// real TUM fr1_rpy subset: every output, the map that follows the poses, the scores, the
// folder rules, and the trajectory against `minemap slam`'s.

#include "minemap/pipeline/run.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <thread>

#include "minemap/core/error.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/pipeline/frame_source.hpp"
#include "minemap/pipeline/run_session.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/slam/system.hpp"
#include "report/headless_chromium.hpp"
#include "support/test_data.hpp"

namespace minemap::pipeline {
namespace {

namespace fs = std::filesystem;

// Tests run in the source folder (minemap_test's WORKING_DIRECTORY).
io::VehicleConfig robot() {
  return io::read_vehicle_config("config/vehicles/inspection-robot.yaml");
}

// A 90-frame recording of a 12 m roadway, made once per test process (ctest runs each test
// in its own process, in parallel: one folder each).
struct RecordingFolder {
  fs::path path;
  ~RecordingFolder() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
};

const fs::path& recording() {
  static const RecordingFolder folder{[] {
    const fs::path dir = fs::temp_directory_path() / "minemap-tests" /
                         ("run-recording-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    sim::RecordingConfig config;
    config.preset = "demo";
    config.roadway.seed = 7;
    config.roadway.length_m = 12.0;
    config.motion.max_frames = 90;
    sim::write_recording(dir, config);
    return dir;
  }()};
  return folder.path;
}

RunConfig run_config(const fs::path& out) {
  RunConfig c;
  c.dataset = recording();
  c.rig = io::read_rig_config(recording() / "camera.yaml");
  c.out = out;
  c.vehicle = robot();
  c.check_map = true;
  return c;
}

nlohmann::json read_json(const fs::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

// The run's own report.html in headless chromium: the 3D view rendered a frame with no
// script error, and its pixels are not the empty background.
void expect_report_renders(const fs::path& out) {
  const auto chromium = test::find_chromium();
  if (!chromium) {
    if (test::running_in_ci()) FAIL() << "CI=true but chromium is not installed";
    std::cout << "chromium not found: the run's report is not opened in a browser\n";
    return;
  }
  const test::BrowserRun b = test::run_headless_chromium(
      *chromium, out / "report.html", out / "shot.png", out, 1280, 1400, std::chrono::seconds(90));
  ASSERT_FALSE(b.timed_out) << b.log;
  EXPECT_EQ(b.exit_code, 0) << b.log;
  EXPECT_NE(b.dom.find("<body data-status=\"ok\""), std::string::npos) << "no 3D frame";
  EXPECT_EQ(b.dom.find("data-errors="), std::string::npos) << "a script error";
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(b.dom, m, std::regex(R"re(data-view-rect="(\d+),(\d+),(\d+),(\d+)")re")));
  const cv::Rect rect(std::stoi(m[1]), std::stoi(m[2]), std::stoi(m[3]), std::stoi(m[4]));
  const cv::Mat shot = cv::imread((out / "shot.png").string(), cv::IMREAD_COLOR);
  ASSERT_EQ(rect & cv::Rect(0, 0, shot.cols, shot.rows), rect);
  cv::Mat gray;
  cv::cvtColor(shot(rect), gray, cv::COLOR_BGR2GRAY);
  cv::Scalar mean, deviation;
  cv::meanStdDev(gray, mean, deviation);
  EXPECT_GT(deviation[0], 10.0) << "the 3D view is blank or one colour";
}

TEST(FrameSource, OfflineDeliversEveryFrameInOrderFiltered) {
  const io::TumDataset dataset = io::TumDataset::open(recording());
  FrameSource source(dataset, {false, 3, 20}, depth::default_chain());
  std::size_t expected = 0;
  while (std::optional<SourcedFrame> f = source.next()) {
    EXPECT_EQ(f->index, expected++);
    EXPECT_EQ(f->filtered_depth.size(), f->frame.depth_m.size());
    EXPECT_GT(cv::countNonZero(f->filtered_depth), 0);
  }
  EXPECT_EQ(expected, 20u);
  EXPECT_EQ(source.dropped(), 0u);
}

TEST(FrameSource, LiveDropsWhatASlowRunCannotTakeAndCountsIt) {
  const io::TumDataset dataset = io::TumDataset::open(recording());
  FrameSource source(dataset, {true, 2, 30}, {});
  std::size_t delivered = 0, last = 0;
  while (std::optional<SourcedFrame> f = source.next()) {
    if (delivered++ > 0) {
      EXPECT_GT(f->index, last);
    }
    last = f->index;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // a run at 10 frames/s
  }
  EXPECT_LT(delivered, 20u);
  EXPECT_EQ(delivered + source.dropped(), 30u);
}

// A live camera does not wait: with --realtime, tracking hands a keyframe to local mapping
// without waiting for it to go idle (half the frames dropped, measured in docs/run.md);
// offline it waits, so that mapping stays at most one keyframe behind.
TEST(RunSlamConfig, OnlyRealtimeRunsHandKeyframesToABusyMapping) {
  RunConfig config;
  EXPECT_TRUE(config.slam.threaded);
  EXPECT_TRUE(RunSession::slam_config(config).mapping_stage.wait_for_idle);
  EXPECT_TRUE(RunSession::slam_config(config).mapping_stage.wait_for_insertion);
  config.realtime = true;
  EXPECT_FALSE(RunSession::slam_config(config).mapping_stage.wait_for_idle);
  EXPECT_TRUE(RunSession::slam_config(config).mapping_stage.wait_for_insertion);
}

TEST(Run, SimulatedRoadwayEndToEnd) {
  const fs::path out = test::scratch_dir() / "run";
  const RunResult result = run_recording(run_config(out));
  for (const fs::path& name : run_outputs()) {
    if (name != "stereo-depth" && name != "checkpoint") {
      EXPECT_TRUE(fs::exists(out / name)) << name;
    }
  }
  EXPECT_FALSE(fs::exists(out / "stereo-depth"));
  EXPECT_FALSE(fs::exists(out / "checkpoint"));  // removed once every output is written
  for (const char* name : {"feasible.png", "feasible.json", "feasible.pgm", "feasible.yaml"}) {
    EXPECT_TRUE(fs::exists(out / "feasible" / name)) << name;
  }
  const nlohmann::json s = read_json(out / "run.json");
  EXPECT_EQ(s, result.summary);
  EXPECT_EQ(s["frames"], 90);
  EXPECT_EQ(s["slam"]["frames_with_pose"], 90);
  EXPECT_EQ(io::read_tum_trajectory(out / "trajectory.txt").size(), 90u);
  // The map follows the poses: it agrees with one built from scratch with the final poses.
  EXPECT_GE(s["map"]["agreement_with_scratch"].get<double>(), 0.999);
  const nlohmann::json& e = s["evaluation"];
  EXPECT_LT(e["ape_se3_m"]["rmse"].get<double>(), 0.05);
  EXPECT_LT(e["dense"]["accuracy_mean_m"].get<double>(), 0.04);
  EXPECT_GT(e["dense"]["completeness"].get<double>(), 0.9);
  EXPECT_LT(e["occupancy"]["free_in_solid_fraction"].get<double>(), 1e-4);
  // Safety: nothing the map calls feasible is infeasible in the true world.
  EXPECT_EQ(s["feasible"]["false_feasible"], 0);
  EXPECT_GT(s["feasible"]["feasible_recall"].get<double>(), 0.5);
  for (const char* stage : {"depth filters", "slam", "occupancy", "feasible", "evaluation"}) {
    EXPECT_TRUE(s["timings"].contains(stage)) << stage;
  }
  const nlohmann::json timings = read_json(out / "timings.json");
  EXPECT_GT(timings["slam"]["calls"].get<int>(), 0);
  EXPECT_GE(timings["slam"]["p95_ms"].get<double>(), timings["slam"]["median_ms"].get<double>());
  expect_report_renders(out);
}

TEST(Run, RefusesAFolderWithAnEarlierRunUnlessForcedAndKeepsForeignFiles) {
  const fs::path out = test::scratch_dir() / "run";
  RunConfig config = run_config(out);
  config.max_frames = 30;
  config.vehicle.reset();
  config.check_map = false;
  (void)run_recording(config);
  { std::ofstream(out / "notes.txt") << "mine\n"; }
  const auto before = fs::last_write_time(out / "run.json");
  try {
    (void)run_recording(config);
    FAIL() << "a second run into a non-empty folder was not refused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  EXPECT_EQ(fs::last_write_time(out / "run.json"), before);
  config.force = true;
  (void)run_recording(config);
  EXPECT_TRUE(fs::exists(out / "notes.txt"));
  EXPECT_FALSE(fs::exists(out / "feasible"));  // without a vehicle: skipped, and said so
  EXPECT_EQ(read_json(out / "run.json")["stages_skipped"].size(), 1u);
}

// A frame tracked with fewer inliers than occupancy_min_inliers reaches the dense cloud but
// not the occupancy map: with a threshold above every frame's count, no frame is integrated.
TEST(Run, WeaklyTrackedFramesStayOutOfTheOccupancyMap) {
  const auto integrated = [](int min_inliers) {
    RunConfig config =
        run_config(test::scratch_dir() / ("run-inliers-" + std::to_string(min_inliers)));
    config.max_frames = 30;
    config.vehicle.reset();
    config.check_map = false;
    config.write_report = false;
    config.slam.threaded = false;
    config.occupancy_min_inliers = min_inliers;
    (void)run_recording(config);
    const nlohmann::json map = read_json(config.out / "run.json")["map"];
    EXPECT_GT(map["dense_points"].get<std::size_t>(), 1000u) << min_inliers;
    return map["frames_integrated"].get<std::size_t>();
  };
  EXPECT_GE(integrated(0), 10u);  // every keyframe and every 3rd other frame of 30
  EXPECT_EQ(integrated(100000), 0u);
}

// In real time a frame taken late leaves the occupancy update to a later one (at most
// realtime_max_deferred in a row), and nothing is lost: the same frames are integrated and the
// final map equals one built from scratch, as without the lateness.
TEST(RunSession, LateFramesDeferTheOccupancyUpdateWithoutLosingFrames) {
  const io::TumDataset dataset = io::TumDataset::open(recording());
  const auto session_with = [&](bool late) {
    RunConfig config = run_config(test::scratch_dir() / "unused");
    config.slam.threaded = false;
    config.realtime_max_deferred = 15;
    const RunTruth truth;
    RunSession session(config, truth, StageTimer{});
    FrameSource source(dataset, {false, 3, 60}, config.filters);
    while (std::optional<SourcedFrame> f = source.next()) {
      if (late && f->index >= 20 && f->index < 45) f->late_ms = 100.0;  // 25 late frames
      (void)session.process(std::move(*f));
    }
    session.finish();
    EXPECT_EQ(session.occupancy_deferred(), late ? 24u : 0u) << "15 in a row, one update, 9";
    const occupancy::OccupancyMap scratch =
        session.occupancy().rebuild_from_scratch(session.poses());
    EXPECT_GE(map_agreement(session.occupancy().map(), scratch), 0.999) << late;
    return session.occupancy().frames_integrated();
  };
  const std::size_t on_time = session_with(false);
  EXPECT_GT(on_time, 20u);
  EXPECT_EQ(session_with(true), on_time);
}

// In real time the recording's span counts the frames the run was too late for as well: the
// real-time factor is that span over the wall time, not the processed frames' span.
TEST(Run, RealTimeFactorSpansTheFramesDroppedToo) {
  RunConfig config = run_config(test::scratch_dir() / "run-realtime");
  config.max_frames = 45;
  config.vehicle.reset();
  config.check_map = false;
  config.write_report = false;
  config.realtime = true;
  (void)run_recording(config);
  const nlohmann::json run = read_json(config.out / "run.json");
  const nlohmann::json& slam = run["slam"];
  EXPECT_EQ(slam["frames"].get<std::size_t>() + slam["dropped_realtime"].get<std::size_t>(), 45u);
  EXPECT_NEAR(run["recording_seconds"].get<double>(), 45.0 / 30.0, 1e-6);
  EXPECT_NEAR(run["real_time_factor"].get<double>(),
              run["recording_seconds"].get<double>() / run["wall_seconds"].get<double>(), 1e-9);
}

TEST(Run, BadVehicleFailsBeforeAnythingIsWritten) {
  const fs::path out = test::scratch_dir() / "never";
  RunConfig config = run_config(out);
  config.vehicle->width_m = -1.0;
  EXPECT_THROW((void)run_recording(config), InputError);
  EXPECT_FALSE(fs::exists(out));
}

TEST(Run, WrongCameraSizeFailsNamingTheImage) {
  const fs::path out = test::scratch_dir() / "never";
  RunConfig config = run_config(out);
  config.rig.depth_camera.width = 320;
  try {
    (void)run_recording(config);
    FAIL() << "a camera of the wrong size was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(".png"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(out));
}

// A stereo recording goes through the depth stage first (our SGM) and then the same pipeline.
TEST(Run, StereoRecordingThroughTheDepthStage) {
  const fs::path rec = test::scratch_dir() / "stereo-recording";
  sim::RecordingConfig recording_config;
  recording_config.roadway.seed = 7;
  recording_config.roadway.length_m = 12.0;
  recording_config.motion.max_frames = 45;
  recording_config.stereo = true;
  recording_config.ir_pattern = true;
  sim::write_recording(rec, recording_config);
  fs::remove_all(rec / "depth");  // the depth must come from the stereo pair
  fs::remove(rec / "depth.txt");
  RunConfig config;
  config.dataset = rec;
  config.rig = io::read_rig_config(rec / "camera.yaml");
  config.out = rec.parent_path() / "run";
  config.stereo = true;
  const RunResult result = run_recording(config);
  EXPECT_TRUE(fs::exists(config.out / "stereo-depth" / "depth.txt"));
  EXPECT_GE(result.tracked, 40u);
  const nlohmann::json& e = result.summary["evaluation"];
  EXPECT_LT(e["ape_se3_m"]["rmse"].get<double>(), 0.1);
  // Scored like any run (the stereo depth itself is less accurate than the simulated RGB-D
  // sensor's: measured 0.12 m mean distance to the surface here, see docs/run.md).
  EXPECT_TRUE(e["dense"].contains("accuracy_mean_m"));
  EXPECT_TRUE(e["occupancy"].contains("free_in_solid"));
  EXPECT_TRUE(result.summary["timings"].contains("stereo depth"));
}

// Single-threaded SLAM is deterministic: the run's trajectory is exactly `minemap slam`'s
// (same frames, same raw depth, same camera-derived settings).
TEST(Run, RealTumTrajectoryEqualsTheSlamStagesAlone) {
  MINEMAP_REQUIRE_DATA(rpy, "tum_rgbd_freiburg1_rpy");
  const fs::path out = test::scratch_dir() / "run";
  RunConfig config;
  config.dataset = rpy;
  config.rig = *io::named_rig("tum-fr1");
  config.out = out;
  config.max_frames = 120;
  config.slam.threaded = false;
  const RunResult result = run_recording(config);
  ASSERT_GT(result.trajectory.size(), 100u);

  slam::SlamConfig slam_config = slam::tum_freiburg1_config();
  slam::SlamSystem slam(config.rig.color_camera(), slam_config);
  const io::TumDataset dataset = io::TumDataset::open(rpy, {0.02, config.rig.depth_scale});
  for (std::size_t i = 0; i < 120; ++i) (void)slam.process(dataset.load(i));
  const Trajectory alone = slam.trajectory();
  ASSERT_EQ(alone.size(), result.trajectory.size());
  // The run's world is the ground truth's start pose; SLAM's is the first camera.
  const Rigid3d world_from_slam =
      result.trajectory.front().world_from_camera * alone.front().world_from_camera.inverse();
  for (std::size_t i = 0; i < alone.size(); ++i) {
    const Rigid3d expected = world_from_slam * alone[i].world_from_camera;
    EXPECT_LT(
        (expected.translation() - result.trajectory[i].world_from_camera.translation()).norm(),
        1e-9);
  }
  const nlohmann::json& e = result.summary["evaluation"];
  EXPECT_LT(e["ape_se3_m"]["rmse"].get<double>(), 0.05);
  EXPECT_TRUE(e["dense"].is_object());  // against the keyframe clouds at the true poses
}

}  // namespace
}  // namespace minemap::pipeline
