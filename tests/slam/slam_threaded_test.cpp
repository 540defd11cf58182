// The threaded SLAM system's teardown on a short simulated roadway: destroying it mid-run,
// with keyframes still queued for the mapping thread, returns within a time limit.

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <future>
#include <memory>
#include <thread>

#include "minemap/io/camera_config.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/slam/system.hpp"

namespace minemap::slam {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kFrames = 40;  // 1.3 s at 30 Hz on a clear roadway

class ThreadedTeardown : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // ctest runs every test in its own process, possibly at once: one folder per process.
    dir_ = fs::temp_directory_path() / "minemap-tests" /
           ("ThreadedTeardown-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    sim::RecordingConfig config;
    config.roadway.length_m = 12.0;
    config.motion.max_frames = static_cast<int>(kFrames);
    (void)sim::write_recording(dir_, config);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
};
fs::path ThreadedTeardown::dir_;

// Keyframes pile up for the mapping thread: tracking never waits for it, asks for a keyframe
// as often as it may, and none is declined for a full queue.
SlamConfig queueing_config() {
  SlamConfig config;
  config.threaded = true;
  config.mapping_stage.wait_for_insertion = false;
  config.mapping_stage.wait_for_idle = false;
  config.mapping_stage.max_queued_keyframes = kFrames;
  config.tracking.min_frames_between_keyframes = 1;
  config.tracking.max_frames_between_keyframes = 1;
  return config;
}

TEST_F(ThreadedTeardown, DestroyingAThreadedSystemMidRunDoesNotHang) {
  const io::TumDataset data = io::TumDataset::open(dir_);
  ASSERT_EQ(data.size(), kFrames);
  std::vector<io::RgbdFrame> frames;
  for (std::size_t i = 0; i < data.size(); ++i) frames.push_back(data.load(i));
  const PinholeCamera camera = io::read_rig_config(dir_ / "camera.yaml").color_camera();

  auto system = std::make_unique<SlamSystem>(camera, queueing_config());
  for (const io::RgbdFrame& frame : frames) (void)system->process(frame);
  ASSERT_GT(system->keyframes_sent(), 2u) << "tracking made too few keyframes to queue any";
  // Mid-run: the mapping thread has not delivered every keyframe sent to it yet.
  EXPECT_LT(system->mapping_records().size(), system->keyframes_sent());

  // No finish(): the destructor must stop the mapping thread and join it. It runs on a
  // thread of its own so that a hang fails the test instead of stalling it.
  auto destroyed = std::make_shared<std::promise<void>>();
  std::future<void> done = destroyed->get_future();
  std::thread([owned = std::move(system), destroyed]() mutable {
    owned.reset();
    destroyed->set_value();
  }).detach();
  if (done.wait_for(std::chrono::seconds(30)) != std::future_status::ready) {
    ADD_FAILURE() << "destroying the threaded SlamSystem took more than 30 s (hang)";
    std::_Exit(1);  // the stuck thread still owns the system: end the process here
  }
}

}  // namespace
}  // namespace minemap::slam
