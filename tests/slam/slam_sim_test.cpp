// SLAM on a short simulated roadway (minemap sim, rendered once per run of this binary):
// the threaded mode tracks every frame within an APE bound, the default mode is
// deterministic, and the keyframe index finds the keyframe of a place seen again.

#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include "minemap/eval/trajectory_metrics.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/slam/system.hpp"

namespace minemap::slam {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kFrames = 150;  // 5 s at 30 Hz, 7.5 m of a clear roadway

class SimulatedRoadway : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // ctest runs every test in its own process, possibly at once: one folder per process.
    dir_ = fs::temp_directory_path() / "minemap-tests" /
           ("SimulatedRoadway-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    sim::RecordingConfig config;
    config.roadway.length_m = 30.0;
    config.motion.max_frames = static_cast<int>(kFrames);
    (void)sim::write_recording(dir_, config);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static io::TumDataset dataset() { return io::TumDataset::open(dir_); }
  static PinholeCamera camera() { return io::read_rig_config(dir_ / "camera.yaml").color_camera(); }
  static fs::path dir_;
};
fs::path SimulatedRoadway::dir_;

double ape_rmse(const Trajectory& reference, const Trajectory& estimate) {
  eval::ApeConfig config;
  config.alignment = eval::Alignment::kSe3;
  return eval::compute_ape(reference, estimate, config).statistics.rmse;
}

double path_length(const Trajectory& trajectory) {
  double length = 0.0;
  for (std::size_t i = 1; i < trajectory.size(); ++i) {
    length += (trajectory[i].world_from_camera.translation() -
               trajectory[i - 1].world_from_camera.translation())
                  .norm();
  }
  return length;
}

TEST_F(SimulatedRoadway, ThreadedModeTracksEveryFrameWithinTheApeBound) {
  const io::TumDataset data = dataset();
  ASSERT_EQ(data.size(), kFrames);
  SlamConfig config;
  config.threaded = true;
  SlamSystem system(camera(), config);
  for (std::size_t i = 0; i < data.size(); ++i) {
    const FrameReport r = system.process(data.load(i));
    EXPECT_TRUE(r.state == TrackingState::kTracked || r.state == TrackingState::kRelocalized)
        << "frame " << i << " " << to_string(r.state);
  }
  system.finish();
  const Trajectory trajectory = system.trajectory();
  ASSERT_EQ(trajectory.size(), kFrames);
  const double length = path_length(*data.groundtruth());
  ASSERT_GT(length, 5.0);
  // The single-threaded mode gives 0.15 % on 100 m (docs/slam.md); 1 % leaves room for
  // the threaded mode's declined keyframes.
  EXPECT_LT(ape_rmse(*data.groundtruth(), trajectory), 0.01 * length);
  EXPECT_TRUE(system.map().invariant_violations().empty());
  std::size_t keyframes = 0;
  for (const FrameReport& r : system.reports()) keyframes += r.new_keyframe != kNoId ? 1 : 0;
  EXPECT_EQ(system.mapping_records().size(), keyframes);
  EXPECT_GE(keyframes, 5u);
}

TEST_F(SimulatedRoadway, DefaultModeIsDeterministic) {
  const io::TumDataset data = dataset();
  std::vector<Trajectory> runs;
  for (int run = 0; run < 2; ++run) {
    SlamSystem system(camera());
    for (std::size_t i = 0; i < 60; ++i) (void)system.process(data.load(i));
    runs.push_back(system.trajectory());
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (std::size_t i = 0; i < runs[0].size(); ++i) {
    EXPECT_EQ(runs[0][i].world_from_camera.translation(),
              runs[1][i].world_from_camera.translation());
    EXPECT_EQ(runs[0][i].world_from_camera.rotation().coeffs(),
              runs[1][i].world_from_camera.rotation().coeffs());
  }
}

// Every 10th frame, seen again (extracted afresh): the index must rank the keyframe
// nearest to it in time among its top 3, and relocalization with the index must put the
// frame where tracking had it.
TEST_F(SimulatedRoadway, KeyframeIndexFindsTheKeyframeOfAPlaceSeenAgain) {
  const io::TumDataset data = dataset();
  SlamConfig config;
  config.index.train_after_keyframes = 10;
  SlamSystem system(camera(), config);
  for (std::size_t i = 0; i < data.size(); ++i) (void)system.process(data.load(i));
  const MapStore& map = system.map();
  ASSERT_TRUE(system.keyframe_index().trained());
  ASSERT_EQ(system.keyframe_index().size(), map.keyframes().size());
  const OrbExtractor extractor(config.orb);
  const RgbdCamera rgbd = RgbdCamera::create(camera(), config.rgbd, extractor.level_scales());
  const Trajectory tracked = system.trajectory();
  int queries = 0, retrieved = 0, relocalized = 0;
  for (std::size_t i = 5; i < data.size(); i += 10) {
    const io::RgbdFrame input = data.load(i);
    cv::Mat gray;
    cv::cvtColor(input.rgb, gray, cv::COLOR_BGR2GRAY);
    const Frame frame =
        make_frame(i, input.timestamp_s, extractor.extract(gray), input.depth_m, camera(), rgbd);
    KeyFrameId nearest = kNoId;
    for (const auto& [id, kf] : map.keyframes()) {
      const auto gap = [&](KeyFrameId k) {
        return std::abs(static_cast<double>(map.keyframe(k).frame.index) - static_cast<double>(i));
      };
      if (nearest == kNoId || gap(id) < gap(nearest)) nearest = id;
    }
    ++queries;
    for (const IndexMatch& m : system.keyframe_index().query(frame, 3)) {
      retrieved += m.keyframe == nearest ? 1 : 0;
    }
    const std::optional<PoseEstimate> estimate =
        relocalize(frame, map, rgbd, config.tracking.relocalization, config.tracking.pose,
                   &system.keyframe_index());
    if (estimate && (estimate->camera_from_world.inverse().translation() -
                     tracked[i].world_from_camera.translation())
                            .norm() < 0.05) {
      ++relocalized;
    }
  }
  // Keyframes are at least 5 frames apart (TrackingConfig::min_frames_between_keyframes), so
  // the nearest in time may share its view with a neighbour that outranks it: 2 misses allowed.
  EXPECT_GE(retrieved, queries - 2) << "of " << queries;
  EXPECT_GE(relocalized, queries - 1) << "of " << queries;
}

}  // namespace
}  // namespace minemap::slam
