// The threaded SLAM system's teardown on TUM fr1_rpy (../shared/data; no rendering, so that
// it stays quick under ThreadSanitizer): destroying it mid-run, with keyframes still queued for
// the mapping thread, returns within a time limit.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <future>
#include <memory>
#include <thread>

#include "minemap/io/camera_config.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/slam/system.hpp"
#include "support/test_data.hpp"

namespace minemap::slam {
namespace {

constexpr std::size_t kFrames = 10;  // a third of a second of fr1_rpy: quick under TSan too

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

TEST(ThreadedTeardown, DestroyingAThreadedSystemMidRunDoesNotHang) {
  MINEMAP_REQUIRE_DATA(folder, "tum_rgbd_freiburg1_rpy");
  const io::TumDataset data = io::TumDataset::open(folder);
  ASSERT_GE(data.size(), kFrames);
  std::vector<io::RgbdFrame> frames;
  for (std::size_t i = 0; i < kFrames; ++i) frames.push_back(data.load(i));
  const PinholeCamera camera = io::tum_freiburg1_rig().color_camera();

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
