// The SLAM map file (slam/map_file.hpp): save -> load -> save is byte-identical, a run
// continued from a saved map follows the uninterrupted one to the bit, localization-only
// leaves the map as loaded, and every kind of bad file is refused with an InputError naming it.

#include "minemap/slam/map_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <iostream>
#include <stdexcept>

#include "minemap/core/error.hpp"
#include "minemap/eval/trajectory_metrics.hpp"
#include "minemap/io/binary_buffer.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/slam/system.hpp"

namespace minemap::slam {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<unsigned char>;

struct Recording {
  fs::path dir;
  io::TumDataset data;
  PinholeCamera camera;
};

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "minemap-tests" /
                       ("SlamMapFile-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A short simulated roadway (the quick SLAM test's world), `frames` frames at 30 Hz; the
// handheld mount walks another path through the same world (its own height, sway and pace).
Recording make_recording(const std::string& name, int frames, bool handheld = false) {
  const fs::path dir = scratch(name);
  sim::RecordingConfig recording;
  recording.roadway.seed = 11;
  recording.render.seed = 11;
  recording.roadway.length_m = 25.0;
  recording.motion.max_frames = frames;
  if (handheld) {
    recording.motion.mount = sim::RigMount::kHandheld;
    recording.motion.speed_mps = 1.2;
  }
  (void)sim::write_recording(dir / "recording", recording);
  return {dir, io::TumDataset::open(dir / "recording"),
          io::read_rig_config(dir / "recording" / "camera.yaml").color_camera()};
}

Bytes read_bytes(const fs::path& file) { return io::read_file_bytes(file); }

void write_bytes(const fs::path& file, const Bytes& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

bool has_pose(const FrameReport& r) {
  return r.state == TrackingState::kTracked || r.state == TrackingState::kRelocalized;
}

// The state with what differs between two runs of the same frames (wall-clock times) zeroed.
SlamState without_times(SlamState state) {
  for (FrameReport& r : state.reports) {
    r.times = {};
    r.total_ms = 0.0;
  }
  return state;
}

// The file's map, index and sensor: the state with tracking's and the run's parts cleared.
Bytes map_part(SlamState state) {
  state.tracker = {};
  state.mapper = {};
  state.reports.clear();
  state.anchors.clear();
  return encode_slam_state(state);
}

// Expects loading `file` to throw InputError whose one-line message names it and says `what`.
void expect_refused(const fs::path& file, const std::string& what, const PinholeCamera& camera,
                    const SlamConfig& config = {}) {
  try {
    (void)SlamSystem::load(file, camera, config);
    ADD_FAILURE() << "loaded " << file << ", expected: " << what;
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(file.string()), std::string::npos) << message;
    EXPECT_NE(message.find(what), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

// The index trains on the first keyframe, so that the small map holds a vocabulary.
SlamConfig small_config() {
  SlamConfig config;
  config.index.train_after_keyframes = 1;
  return config;
}

// The small map the bad-file tests start from: the first frames of the roadway.
class SmallMap : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    recording_ = new Recording(make_recording("small", 8));
    SlamSystem system(recording_->camera, small_config());
    for (std::size_t i = 0; i < recording_->data.size(); ++i) {
      (void)system.process(recording_->data.load(i));
    }
    ASSERT_FALSE(system.map().keyframes().empty());
    system.save(recording_->dir / "small.slam");
    bytes_ = new Bytes(read_bytes(recording_->dir / "small.slam"));
  }
  static void TearDownTestSuite() {
    fs::remove_all(recording_->dir);
    delete recording_;
    delete bytes_;
  }
  [[nodiscard]] fs::path file(const std::string& name) const { return recording_->dir / name; }
  // Writes bytes with their CRC-32 recomputed, so that the check under test is reached.
  [[nodiscard]] fs::path with_checksum(const std::string& name, Bytes bytes) const {
    const std::uint32_t sum = crc32(bytes.data(), bytes.size() - 4);
    for (int i = 0; i < 4; ++i)
      bytes[bytes.size() - 4 + i] = static_cast<unsigned char>(sum >> (8 * i));
    write_bytes(file(name), bytes);
    return file(name);
  }
  static Recording* recording_;
  static Bytes* bytes_;
};

Recording* SmallMap::recording_ = nullptr;
Bytes* SmallMap::bytes_ = nullptr;

TEST(SlamMapFileCrc, MatchesTheStandardCheckValue) {
  const std::string check = "123456789";
  EXPECT_EQ(crc32(reinterpret_cast<const unsigned char*>(check.data()), check.size()), 0xCBF43926u);
  EXPECT_EQ(crc32(nullptr, 0), 0u);
}

TEST_F(SmallMap, SaveLoadSaveIsByteIdentical) {
  const auto system = SlamSystem::load(file("small.slam"), recording_->camera, small_config());
  EXPECT_TRUE(system->keyframe_index().trained());
  system->save(file("again.slam"));
  EXPECT_EQ(read_bytes(file("again.slam")), *bytes_);
  EXPECT_TRUE(system->map().invariant_violations().empty());
  EXPECT_EQ(system->reports().size(), recording_->data.size());
}

TEST_F(SmallMap, TruncatedFilesAreRefused) {
  for (const std::size_t size :
       {std::size_t{0}, std::size_t{5}, std::size_t{8}, std::size_t{19}, std::size_t{20},
        std::size_t{23}, bytes_->size() / 2, bytes_->size() - 4, bytes_->size() - 1}) {
    write_bytes(file("short.slam"),
                Bytes(bytes_->begin(), bytes_->begin() + static_cast<long>(size)));
    expect_refused(file("short.slam"), size < 8 ? "bad magic" : "truncated", recording_->camera);
  }
}

TEST_F(SmallMap, AFlippedByteIsRefusedByTheChecksum) {
  for (const std::size_t at : {std::size_t{30}, bytes_->size() / 3, bytes_->size() - 10}) {
    Bytes bytes = *bytes_;
    bytes[at] ^= 0x10;
    write_bytes(file("flipped.slam"), bytes);
    expect_refused(file("flipped.slam"), "checksum mismatch", recording_->camera);
  }
}

TEST_F(SmallMap, AForeignFileIsRefusedByItsMagic) {
  Bytes bytes = *bytes_;
  bytes[0] = 'P';
  write_bytes(file("foreign.slam"), bytes);
  expect_refused(file("foreign.slam"), "bad magic", recording_->camera);
}

TEST_F(SmallMap, AnotherVersionIsRefused) {
  Bytes bytes = *bytes_;
  bytes[8] = 2;
  write_bytes(file("v2.slam"), bytes);
  expect_refused(file("v2.slam"), "format version 2, this build reads version 1",
                 recording_->camera);
}

TEST_F(SmallMap, AnotherCameraIsRefused) {
  PinholeCamera other = recording_->camera;
  other.fx += 1.0;
  expect_refused(file("small.slam"), "the map was made with camera", other);
  other = recording_->camera;
  other.width += 2;
  expect_refused(file("small.slam"), "the map was made with camera", other);
  SlamConfig pyramid;
  pyramid.orb.levels = 6;
  expect_refused(file("small.slam"), "ORB levels", recording_->camera, pyramid);
}

TEST_F(SmallMap, ALyingCountIsRefusedWithoutAllocatingIt) {
  // The first count of the payload: the keyframes, after the sensor (4 + 8 + 72 + 4 + 8 bytes)
  // and the map's tag and next ids (4 + 16).
  const std::size_t keyframe_count = 20 + 4 + 8 + 72 + 4 + 8 + 4 + 16;
  Bytes bytes = *bytes_;
  for (int i = 0; i < 8; ++i) bytes[keyframe_count + i] = 0xff;
  expect_refused(with_checksum("count.slam", bytes), "keyframe count", recording_->camera);
  bytes = *bytes_;
  // The payload size (u64 at 12), one byte short: the last section reads past it.
  std::uint64_t size = 0;
  for (int i = 7; i >= 0; --i) size = size << 8 | bytes[12 + static_cast<std::size_t>(i)];
  --size;
  for (std::size_t i = 0; i < 8; ++i) bytes[12 + i] = static_cast<unsigned char>(size >> (8 * i));
  expect_refused(with_checksum("size.slam", bytes), "after the end of the map", recording_->camera);
}

TEST_F(SmallMap, InconsistentIdsAreRefused) {
  const SlamState good = decode_slam_state(*bytes_, file("small.slam"));
  const auto refused = [&](const std::string& name, const SlamState& state,
                           const std::string& what) {
    write_bytes(file(name), encode_slam_state(state));
    expect_refused(file(name), what, recording_->camera);
  };
  SlamState state = good;
  state.map.keyframes.begin()->second.points.front() = 1'000'000;
  refused("point.slam", state, "refers to a missing map point");
  state = good;
  state.map.points.begin()->second.observations[0] = 100'000;
  refused("feature.slam", state, "observation that no keyframe feature holds");
  state = good;
  state.map.keyframes.begin()->second.parent = state.map.keyframes.begin()->first;
  refused("parent.slam", state, "missing parent");
  state = good;
  state.map.keyframes.begin()->second.frame.features.front().octave = 40;
  refused("octave.slam", state, "octave 40");
  state = good;
  state.reports.clear();
  refused("reports.slam", state, "more frame poses than frames");
  state = good;
  state.anchors.front().reference = 77;
  refused("anchor.slam", state, "keyframe 77");
  ASSERT_FALSE(good.index.vocabulary.nodes.empty());
  state = good;
  state.index.vocabulary.nodes.front().children.front() = 0;
  refused("vocabulary.slam", state, "vocabulary node 0 has a child out of order");
  state = good;
  state.index.idf.pop_back();
  refused("idf.slam", state, "idf values");
  state = good;
  state.tracker.reference_keyframe = kNoId;
  refused("reference.slam", state, "reference keyframe -1");
  state = good;
  state.map.erased[1000] = {1000, Rigid3d()};
  refused("erased.slam", state, "erased keyframe 1000");
}

TEST_F(SmallMap, SavingWhileLostWorksAndTheLoadedSystemRelocalizes) {
  SlamSystem system(recording_->camera);
  const io::TumDataset& data = recording_->data;
  for (std::size_t i = 0; i + 2 < data.size(); ++i) (void)system.process(data.load(i));
  io::RgbdFrame dark = data.load(data.size() - 2);
  dark.rgb.setTo(0);
  dark.depth_m.setTo(0.0f);
  ASSERT_EQ(system.process(dark).state, TrackingState::kLost);
  system.save(file("lost.slam"));
  const auto loaded = SlamSystem::load(file("lost.slam"), recording_->camera);
  loaded->save(file("lost-again.slam"));
  EXPECT_EQ(read_bytes(file("lost.slam")), read_bytes(file("lost-again.slam")));
  EXPECT_FALSE(loaded->state().tracker.last.has_value());
  EXPECT_TRUE(has_pose(loaded->process(data.load(data.size() - 1))));
}

TEST_F(SmallMap, TheThreadedModeSavesAfterFinishAndGoesOnInEitherMode) {
  SlamConfig threaded;
  threaded.threaded = true;
  SlamSystem system(recording_->camera, threaded);
  const io::TumDataset& data = recording_->data;
  for (std::size_t i = 0; i + 1 < data.size(); ++i) (void)system.process(data.load(i));
  EXPECT_THROW(system.save(file("threaded.slam")), std::logic_error);
  system.finish();
  system.save(file("threaded.slam"));
  // What the threaded run mapped goes on in the single-threaded mode.
  const auto loaded = SlamSystem::load(file("threaded.slam"), recording_->camera);
  EXPECT_EQ(loaded->map().keyframes().size(), system.map().keyframes().size());
  EXPECT_TRUE(has_pose(loaded->process(data.load(data.size() - 1))));
  // And in the threaded mode, on a new mapping thread.
  const auto loaded_threaded =
      SlamSystem::load(file("threaded.slam"), recording_->camera, threaded);
  EXPECT_TRUE(has_pose(loaded_threaded->process(data.load(data.size() - 1))));
  loaded_threaded->finish();
  EXPECT_EQ(loaded_threaded->map().keyframes().size(), system.map().keyframes().size());
}

TEST_F(SmallMap, LocalizeOnlyWithoutAMapTracksNothing) {
  SlamConfig config;
  config.localize_only = true;
  SlamSystem system(recording_->camera, config);
  EXPECT_EQ(system.process(recording_->data.load(0)).state, TrackingState::kNotInitialized);
  EXPECT_TRUE(system.map().keyframes().empty());
}

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

double ape_rmse(const io::TumDataset& data, const Trajectory& estimate) {
  eval::ApeConfig ape;
  ape.alignment = eval::Alignment::kSe3;
  return eval::compute_ape(*data.groundtruth(), estimate, ape).statistics.rmse;
}

constexpr int kFrames = 80;
constexpr std::size_t kSplit = 40;

// One mapping run over the sequence, saved half-way and at the end; a second system loaded
// from the half-way file does the rest; a third localizes over the whole sequence again
// against the final map. One test, so that the sequence is mapped once.
TEST(SlamMapFileRun, ContinuedRunMatchesTheUninterruptedOneAndLocalizeOnlyKeepsTheMap) {
  const Recording recording = make_recording("run", kFrames);
  const io::TumDataset& data = recording.data;
  SlamConfig config;
  config.index.train_after_keyframes = 8;  // so that the index is saved trained, and used
  SlamSystem uninterrupted(recording.camera, config);
  for (std::size_t i = 0; i < data.size(); ++i) {
    if (i == kSplit) uninterrupted.save(recording.dir / "half.slam");
    (void)uninterrupted.process(data.load(i));
  }
  auto start = std::chrono::steady_clock::now();
  uninterrupted.save(recording.dir / "full.slam");
  const double save_ms = ms_since(start);

  // Continued: the second half from the half-way file.
  const auto continued = SlamSystem::load(recording.dir / "half.slam", recording.camera, config);
  for (std::size_t i = kSplit; i < data.size(); ++i) (void)continued->process(data.load(i));
  const Trajectory a = uninterrupted.trajectory(), b = continued->trajectory();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].timestamp_s, b[i].timestamp_s);
    EXPECT_EQ(a[i].world_from_camera.translation(), b[i].world_from_camera.translation()) << i;
    EXPECT_EQ(a[i].world_from_camera.rotation().coeffs(),
              b[i].world_from_camera.rotation().coeffs())
        << i;
  }
  EXPECT_EQ(encode_slam_state(without_times(uninterrupted.state())),
            encode_slam_state(without_times(continued->state())));

  // Round trip of the full map, and its figures.
  const Bytes full = read_bytes(recording.dir / "full.slam");
  start = std::chrono::steady_clock::now();
  const auto reloaded = SlamSystem::load(recording.dir / "full.slam", recording.camera, config);
  EXPECT_TRUE(reloaded->keyframe_index().trained());
  const double load_ms = ms_since(start);
  reloaded->save(recording.dir / "full-again.slam");
  EXPECT_EQ(read_bytes(recording.dir / "full-again.slam"), full);
  std::cout << "map of " << uninterrupted.map().keyframes().size() << " keyframes, "
            << uninterrupted.map().points().size() << " points: " << full.size() << " bytes, save "
            << save_ms << " ms, load " << load_ms << " ms\n";
  RecordProperty("map_file_bytes", std::to_string(full.size()));

  // Localization only, the whole sequence again against the final map.
  SlamConfig localize = config;
  localize.localize_only = true;
  const auto localizer = SlamSystem::load(recording.dir / "full.slam", recording.camera, localize);
  std::size_t localized = 0;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const FrameReport r = localizer->process(data.load(i));
    localized += has_pose(r) ? 1 : 0;
    // The pass starts over at the sequence's first frame, 4 m behind where the map's run ended:
    // not a continuation, so it starts from relocalization (SlamConfig::resume_max_gap_s).
    if (i == 0) {
      EXPECT_EQ(r.state, TrackingState::kRelocalized);
    }
  }
  std::cout << "localize-only: " << localized << " of " << data.size() << " frames\n";
  EXPECT_GE(localized, static_cast<std::size_t>(0.95 * kFrames));
  const Trajectory all = localizer->trajectory();
  const double pass_ape =
      ape_rmse(data, Trajectory(all.end() - static_cast<long>(localized), all.end()));
  const double mapping_ape = ape_rmse(data, uninterrupted.trajectory());
  std::cout << "localize-only APE " << pass_ape << " m, mapping run " << mapping_ape << " m\n";
  EXPECT_LE(pass_ape, 2.0 * mapping_ape);
  const SlamState loaded = read_slam_file(recording.dir / "full.slam");
  EXPECT_EQ(map_part(localizer->state()), map_part(loaded));
  EXPECT_EQ(localizer->reports().size(), 2 * data.size());
  fs::remove_all(recording.dir);
}

// The localization target: a second pass over a mapped roadway on another path (a
// handheld walk through the world the vehicle mapped) is localized on >= 95 % of its frames,
// with an APE within 2x of the mapping run's.
// The threaded mode's checkpoint mid-run: the run goes on after it, and a threaded system
// loaded from it goes on as well. Threads make neither bit-exact: both must track every frame
// and end within centimetres of each other, and the checkpoint holds the first half as the
// run had it then.
TEST(SlamMapFileRun, ThreadedCheckpointLetsTheRunAndAResumedSystemGoOn) {
  const Recording recording = make_recording("threaded-checkpoint", kFrames);
  const io::TumDataset& data = recording.data;
  SlamConfig config;
  config.threaded = true;
  SlamSystem run(recording.camera, config);
  for (std::size_t i = 0; i < kSplit; ++i) ASSERT_TRUE(has_pose(run.process(data.load(i))));
  const SlamState state = run.checkpoint();
  write_slam_file(recording.dir / "checkpoint.slam", state);
  EXPECT_EQ(state.reports.size(), kSplit);
  EXPECT_EQ(state.anchors.size(), kSplit);
  for (const auto& anchor : state.anchors) EXPECT_NE(anchor.reference, kNoId);
  const std::size_t keyframes_at_checkpoint = state.map.keyframes.size();
  for (std::size_t i = kSplit; i < data.size(); ++i) {
    EXPECT_TRUE(has_pose(run.process(data.load(i)))) << i;
  }
  run.finish();
  EXPECT_GT(run.map().keyframes().size(), keyframes_at_checkpoint);
  EXPECT_EQ(run.keyframes_sent(), run.mapping_records().size());

  const auto resumed =
      SlamSystem::load(recording.dir / "checkpoint.slam", recording.camera, config);
  for (std::size_t i = kSplit; i < data.size(); ++i) {
    EXPECT_TRUE(has_pose(resumed->process(data.load(i)))) << i;
  }
  resumed->finish();
  const Trajectory a = run.trajectory(), b = resumed->trajectory();
  ASSERT_EQ(a.size(), data.size());
  ASSERT_EQ(b.size(), data.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].timestamp_s, b[i].timestamp_s);
    EXPECT_LT((a[i].world_from_camera.translation() - b[i].world_from_camera.translation()).norm(),
              0.05)
        << i;
  }
  fs::remove_all(recording.dir);  // 63 MB a run, left in /tmp until now
}

TEST(SlamMapFileRun, LocalizeOnlyFollowsAnotherPathThroughTheMappedWorld) {
  const Recording mapped = make_recording("mapped", kFrames);
  const Recording other = make_recording("other", kFrames, true);
  SlamSystem mapping(mapped.camera);
  for (std::size_t i = 0; i < mapped.data.size(); ++i) (void)mapping.process(mapped.data.load(i));
  mapping.save(mapped.dir / "map.slam");
  SlamConfig localize;
  localize.localize_only = true;
  const auto localizer = SlamSystem::load(mapped.dir / "map.slam", other.camera, localize);
  const std::size_t before = localizer->anchors().size();
  for (std::size_t i = 0; i < other.data.size(); ++i) (void)localizer->process(other.data.load(i));
  const std::vector<SlamSystem::FrameAnchor>& anchors = localizer->anchors();
  const std::size_t localized = anchors.size() - before;
  const Trajectory all = localizer->trajectory();
  const Trajectory pass(all.begin() + static_cast<long>(before), all.end());
  const double mapping_ape = ape_rmse(mapped.data, mapping.trajectory());
  const double pass_ape = ape_rmse(other.data, pass);
  std::cout << "another path: " << localized << " of " << other.data.size()
            << " frames localized, APE " << pass_ape << " m (mapping run " << mapping_ape
            << " m)\n";
  RecordProperty("localize_ape_m", std::to_string(pass_ape));
  EXPECT_GE(localized, static_cast<std::size_t>(0.95 * kFrames));
  EXPECT_LE(pass_ape, 2.0 * mapping_ape);
  EXPECT_EQ(map_part(localizer->state()), map_part(read_slam_file(mapped.dir / "map.slam")));
  fs::remove_all(mapped.dir);
  fs::remove_all(other.dir);
}

}  // namespace
}  // namespace minemap::slam
