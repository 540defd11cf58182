#pragma once
// The RGB-D SLAM system: one call per frame, in order. By default single-threaded and
// deterministic: extraction -> tracking -> (keyframe) local mapping, every frame processed.
// With SlamConfig::threaded, local mapping runs on its own thread (MappingStage) that owns
// the map; tracking works on the snapshot it publishes after each keyframe.

#include <filesystem>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/point_cloud.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/slam/frame.hpp"
#include "minemap/slam/keyframe_index.hpp"
#include "minemap/slam/local_mapping.hpp"
#include "minemap/slam/loop_closing.hpp"
#include "minemap/slam/map_store.hpp"
#include "minemap/slam/mapping_stage.hpp"
#include "minemap/slam/orb_extractor.hpp"
#include "minemap/slam/tracking.hpp"

namespace minemap::slam {

struct SlamConfig {
  OrbConfig orb;
  RgbdCameraConfig rgbd;
  TrackingConfig tracking;
  LocalMappingConfig local_mapping;
  // The map starts from the first frame with more than min_initial_features keypoints (ORB-SLAM's
  // stereo/RGB-D rule), min_initial_depth_features of them with depth (its least number of new
  // points per keyframe). Requiring 500 with depth kept weak-texture roadways from starting.
  int min_initial_features = 500;
  int min_initial_depth_features = 100;
  bool compensate_depth_delay = true;
  // Rolling shutter of the colour camera: top-to-bottom readout time (0: global shutter).
  // Keypoints are turned to the middle row's exposure (make_frame, ExposureTiming).
  double rolling_shutter_readout_s = 0.0;
  KeyframeIndexConfig index;  // bag-of-words relocalization and loop candidates
  LoopClosingConfig loop_closing;
  bool threaded = false;  // local mapping on its own thread (not deterministic)
  MappingStageConfig mapping_stage;
  // Contrast normalization (CLAHE) of frames whose mean grey level is below this (0: never,
  // 256: every frame). Off by default: it did not help on the sequences measured (docs/slam.md).
  double clahe_below_mean = 0.0;
  double clahe_clip_limit = 2.0;
  int clahe_tiles = 8;
  // Tracking and relocalization against a loaded map that stays as it was: no keyframes, no
  // local mapping, not even the points' visible/found counters move (docs/slam.md, "Saving
  // and loading a map"). Single-threaded; with an empty map no frame is tracked.
  bool localize_only = false;
  // A loaded map's tracker goes on from the saved last frame and velocity only when the first
  // frame after loading follows it in time, later by at most this (a camera at 30 Hz has 0.033 s
  // between frames); a frame that is earlier or later (another recording, a later shift) starts
  // from relocalization instead, as the motion model would project the map from the wrong place.
  double resume_max_gap_s = 1.0;
};

struct SlamState;  // slam/map_file.hpp

// SlamConfig for the TUM Freiburg-1 Kinect (io::tum_freiburg1_rig): the virtual-stereo weight
// kTumStereoWeight and the colour camera's rolling-shutter readout, applied to `config`.
[[nodiscard]] SlamConfig tum_freiburg1_config(SlamConfig config = {});

struct FrameReport {
  std::size_t index = 0;
  double timestamp_s = 0.0;
  TrackingState state = TrackingState::kNotInitialized;
  int features = 0;
  int features_with_depth = 0;
  int dust_specks = 0;       // pixels painted out before extraction (dust_filter.hpp)
  int rejected_on_dust = 0;  // keypoints left out next to a remaining speck
  bool contrast_normalized = false;
  int inliers = 0;
  int relocalizations_refused = 0;  // verified, but beyond the motion bound (TrackingConfig)
  double refused_distance_m = 0.0;  // the first of them: from the last tracked pose
  KeyFrameId new_keyframe = kNoId;  // made from this frame (threaded: once it is mapped)
  bool loop_closed = false;         // a loop closure was corrected on this frame's keyframe
  bool keyframe_declined = false;   // threaded: wanted, but local mapping was busy
  bool waited_for_mapping = false;  // threaded: waited for the keyframe in flight to be
                                    // inserted (MappingStageConfig::wait_for_insertion)
  StageTimes times;                 // threaded: local_mapping_ms is the stage's, off this frame
  double total_ms = 0.0;
};

class SlamSystem {
 public:
  // camera: the colour camera (its distortion is removed from keypoints).
  SlamSystem(const PinholeCamera& camera, SlamConfig config = {});
  // Goes on from a saved state (map_file.hpp) made with the same camera and ORB pyramid, in
  // either mode; throws InputError otherwise.
  SlamSystem(const PinholeCamera& camera, SlamConfig config, SlamState state);
  // Reads a map file and goes on from it; InputError naming the file for a bad file or another
  // camera.
  static std::unique_ptr<SlamSystem> load(const std::filesystem::path& file,
                                          const PinholeCamera& camera, SlamConfig config = {});
  ~SlamSystem();
  SlamSystem(const SlamSystem&) = delete;
  SlamSystem& operator=(const SlamSystem&) = delete;

  // rgb: CV_8UC3 BGR (or CV_8UC1 gray); depth_m: CV_32FC1 metres registered to it,
  // 0 = invalid. The depth image's own stamp is used to undo the camera's rotation
  // between the two exposures (predicted by the motion model).
  FrameReport process(const io::RgbdFrame& input);
  // Threaded mode: maps the keyframes still queued, stops the mapping thread and takes its
  // map back, so that the accessors below see the final map (until then they see the last
  // snapshot). Nothing to do in the single-threaded mode. process() must not follow.
  void finish();
  // Everything needed to go on later (map_file.hpp); the threaded mode only after finish().
  [[nodiscard]] SlamState state() const;
  // Everything needed to go on later, at any point of a run and in either mode: the threaded
  // mode first maps every queued keyframe, takes its map back as finish() does, and starts a
  // new mapping thread on it, so that process() may follow and goes on as it would have
  // (tracking pauses for the keyframe in hand). The run's checkpoints use it.
  [[nodiscard]] SlamState checkpoint();
  // Writes state() to a map file, atomically. Throws std::logic_error in the threaded mode
  // before finish().
  void save(const std::filesystem::path& file) const;

  [[nodiscard]] bool threaded() const { return config_.threaded; }
  // Threaded mode: what the mapping stage did with each keyframe delivered so far.
  [[nodiscard]] const std::vector<KeyframeRecord>& mapping_records() const { return records_; }
  // Threaded mode: keyframes handed to the mapping stage so far (mapped or still queued).
  [[nodiscard]] std::uint64_t keyframes_sent() const { return sent_before_ + jobs_pushed_; }
  [[nodiscard]] const KeyframeIndex& keyframe_index() const { return index_; }
  // Every loop closure so far, in order, with the keyframes it moved (loop_closing.hpp).
  [[nodiscard]] const std::vector<LoopClosure>& loop_closures() const { return closures_; }

  // Every frame with a pose (tracked or relocalized), expressed through its reference
  // keyframe so that later keyframe corrections carry over.
  [[nodiscard]] Trajectory trajectory() const;
  [[nodiscard]] Trajectory keyframe_trajectory() const;
  [[nodiscard]] PointCloud sparse_map() const;
  [[nodiscard]] const MapStore& map() const { return map_; }
  [[nodiscard]] const std::vector<FrameReport>& reports() const { return reports_; }

  // A frame's pose as tracking left it: relative to its reference keyframe, so that the
  // keyframe's current pose (map().world_from_keyframe) places it wherever bundle
  // adjustment (or a loop closure) has moved that keyframe since. A keyframe's own frame
  // has the identity.
  struct FrameAnchor {
    double timestamp_s;
    KeyFrameId reference;  // threaded: kNoId until the frame's keyframe is mapped
    Rigid3d keyframe_from_camera;
  };
  // One per frame with a pose, in frame order (the entries of trajectory()).
  [[nodiscard]] const std::vector<FrameAnchor>& anchors() const { return poses_; }

 private:
  using FramePose = FrameAnchor;
  [[nodiscard]] bool can_initialize(const FrameReport& report) const;
  void initialize(Frame frame, FrameReport& report);
  void track(Frame frame, FrameReport& report, const FrameRebuilder& rebuild);
  void localize(const Frame& frame, FrameReport& report, const FrameRebuilder& rebuild);
  void restore(SlamState state);
  [[nodiscard]] SlamState collect_state() const;
  // Threaded mode: a mapping thread on the current map, mapper and loop closer.
  void start_stage();
  // Threaded mode: maps what is queued, stops the thread and takes its results back.
  void take_back_stage();
  // The first frame after loading: forgets the saved motion unless the frame follows it.
  void resume(double timestamp_s);
  void track_threaded(Frame frame, FrameReport& report, const FrameRebuilder& rebuild);
  // Copies tracking's state, inliers and stage times into the report; true when it has a pose.
  static bool report_tracking(const TrackingResult& tracked, FrameReport& report);
  void push_keyframe(Frame frame, const Rigid3d& camera_from_world,
                     const std::vector<MapPointId>& matches, bool initial);
  void install(std::unique_ptr<MapSnapshot> snapshot, FrameReport& current);
  void apply_records(std::vector<KeyframeRecord> records, FrameReport* current);
  [[nodiscard]] std::vector<CounterDelta> counter_changes();
  [[nodiscard]] ExposureTiming exposure_timing(const io::RgbdFrame& input) const;

  PinholeCamera camera_;
  SlamConfig config_;
  OrbExtractor extractor_;
  RgbdCamera rgbd_;
  MapStore map_;
  Tracker tracker_;
  LocalMapper mapper_;
  KeyframeIndex index_;
  LoopCloser closer_;
  std::vector<LoopClosure> closures_;
  std::vector<FrameReport> reports_;
  std::vector<FramePose> poses_;
  std::optional<double> resumed_after_s_;  // loaded: the saved last frame's time, until resume()
  // Threaded mode only.
  std::unique_ptr<MappingStage> stage_;
  std::uint64_t jobs_pushed_ = 0;  // to the current stage
  std::uint64_t sent_before_ = 0;  // to earlier stages (before a checkpoint)
  std::size_t records_settled_ = 0, closures_settled_ = 0;  // from earlier stages, complete
  bool awaiting_keyframe_ = false;  // the last keyframe pushed is in no snapshot installed yet
  std::vector<KeyframeRecord> records_;
  std::map<std::size_t, std::size_t> unmapped_keyframe_poses_;  // frame index -> poses_ entry
  std::vector<std::pair<int, int>> counters_at_install_;        // per map_ point: visible, found
  std::vector<CounterDelta> pending_counters_;
};

// How the threaded mode's mapping stage kept up: its keyframe records and the frames'
// reports summarized (all zero in the single-threaded mode). Medians are upper medians.
struct MappingStageSummary {
  std::size_t keyframes_mapped = 0;
  std::size_t keyframes_declined = 0;
  std::size_t frames_waited_for_mapping = 0;
  std::size_t max_queue_length = 0;
  std::size_t keyframes_not_refined = 0;
  std::size_t adjustments_stopped_early = 0;
  double median_wait_ms = 0.0, max_wait_ms = 0.0;
  double median_new_points_ready_ms = 0.0, max_new_points_ready_ms = 0.0;
  double median_mapping_ms = 0.0, max_mapping_ms = 0.0;
  double median_snapshot_ms = 0.0;
};
[[nodiscard]] MappingStageSummary summarize_mapping_stage(const SlamSystem& system);

}  // namespace minemap::slam
