#pragma once
// The threaded mode's local-mapping stage: a thread that owns the map store and the keyframe
// index. Tracking hands it keyframes through a blocking queue (no polling: the thread sleeps
// on a condition variable) and the stage publishes a snapshot of the map for tracking to
// take twice per keyframe: once the keyframe and its new points are in (LocalMapper::insert,
// milliseconds), and again after fusion, local bundle adjustment and keyframe culling
// (LocalMapper::refine), which is skipped, as in ORB-SLAM, when the next keyframe is
// already waiting, and whose bundle adjustment ends early when one arrives. Tracking never touches
// the stage's store. The visible/found counters tracking increments on its copy travel back with
// the next keyframe and are applied here, as are the keyframe's tracked observations (by point id;
// points erased in the meantime are skipped). The only lock guards the queue and the published
// snapshot.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "minemap/slam/keyframe_index.hpp"
#include "minemap/slam/local_mapping.hpp"
#include "minemap/slam/loop_closing.hpp"
#include "minemap/slam/map_store.hpp"

namespace minemap::slam {

struct MappingStageConfig {
  // Keyframes waiting (not yet started) beyond which tracking's keyframe requests are
  // declined: ORB-SLAM's "local mapping accepts keyframes".
  std::size_t max_queued_keyframes = 1;
  // Tracking waits before its next frame until the keyframe it sent is inserted (new points
  // from depth, milliseconds; bundle adjustment still runs alongside), so the next frame
  // tracks those points as in the single-threaded mode. Without it, tracking waits only
  // where it would otherwise lose the frame.
  bool wait_for_insertion = true;
  // Before sending a keyframe, tracking waits until the stage has finished the previous one
  // (refinement included), so mapping is never more than one keyframe behind; under load
  // tracking slows down instead of running ahead of the map and losing it. Off: the
  // keyframe is declined while one waits (ORB-SLAM's behaviour).
  bool wait_for_idle = true;
};

struct CounterDelta {
  MapPointId point = kNoId;
  int visible = 0;
  int found = 0;
};

struct KeyframeJob {
  Frame frame;
  Rigid3d camera_from_world;
  std::vector<MapPointId> matches;  // per feature
  bool initial = false;             // map initialization: every depth feature a point
  std::vector<CounterDelta> counters;
};

// What the stage made of one keyframe.
struct KeyframeRecord {
  std::size_t frame_index = 0;
  KeyFrameId keyframe = kNoId;
  double wait_ms = 0.0;             // queued until mapping started
  double insert_ms = 0.0;           // queued until its snapshot with the new points was ready
  double mapping_ms = 0.0;          // local mapping and index updates (both steps)
  double snapshot_ms = 0.0;         // copying the map for tracking (both snapshots)
  bool refined = false;             // false: refine() skipped because the next keyframe waited
  bool adjustment_stopped = false;  // bundle adjustment ended early for the next keyframe
  bool loop_closed = false;         // loop closing corrected a loop on this keyframe
  std::size_t queue_length = 0;     // jobs waiting when it was queued (itself excluded)
};

struct MapSnapshot {
  std::uint64_t keyframes_inserted = 0;  // jobs whose keyframe it holds
  MapStore map;
  KeyframeIndex index;
  // Keyframes it is the first snapshot taken to hold (their mapping_ms and refined are not
  // final yet: finish() gives the complete records).
  std::vector<KeyframeRecord> records;
  std::vector<LoopClosure> closures;  // corrected since the last snapshot taken
};

class MappingStage {
 public:
  // Loop closing, when its config enables it, runs on the stage's thread after refinement.
  MappingStage(MapStore map, LocalMapper mapper, KeyframeIndex index, LoopCloser closer,
               MappingStageConfig config = {});
  // Stops the thread (queued keyframes are dropped) and joins it.
  ~MappingStage();
  MappingStage(const MappingStage&) = delete;
  MappingStage& operator=(const MappingStage&) = delete;

  // False while the queue is full or a loop correction runs.
  [[nodiscard]] bool accepts_keyframe() const;
  // Queues a keyframe; returns the number of jobs pushed so far. Rethrows an error of the
  // stage's thread.
  std::uint64_t push(KeyframeJob job);
  // The newest published snapshot if there is one not taken yet, else null.
  [[nodiscard]] std::unique_ptr<MapSnapshot> take_snapshot();
  // Blocks until the stage has nothing queued or in hand, or is correcting a loop; returns the
  // newest snapshot not taken yet (null if none).
  [[nodiscard]] std::unique_ptr<MapSnapshot> wait_idle();
  // Blocks until the keyframes of `jobs` jobs are inserted and returns the newest snapshot.
  [[nodiscard]] std::unique_ptr<MapSnapshot> wait_snapshot(std::uint64_t jobs);

  struct Final {
    MapStore map;
    KeyframeIndex index;
    std::vector<KeyframeRecord> records;  // every keyframe mapped, complete
    std::vector<LoopClosure> closures;    // every loop closure
    LocalMapper::State mapper;            // what goes on in a later stage (a checkpoint)
    LoopCloser::State loops;
  };
  // Maps every queued keyframe, stops the thread and hands the store back.
  [[nodiscard]] Final finish();

 private:
  struct QueuedJob {
    KeyframeJob job;
    std::chrono::steady_clock::time_point queued;
    std::size_t queue_length = 0;
  };
  void run();
  void process(QueuedJob queued);
  // Copies the map for tracking and publishes it with the record of a keyframe it is the
  // first to hold; returns the milliseconds the copy took.
  double publish(const KeyframeRecord* delivered, bool job_done);
  // A keyframe is queued, or the stage is being destroyed: either ends refinement early.
  [[nodiscard]] bool job_waiting() const;
  void rethrow_locked() const;
  void set_closing(bool closing);

  MappingStageConfig config_;
  // Owned by the stage's thread while it runs.
  MapStore map_;
  LocalMapper mapper_;
  KeyframeIndex index_;
  LoopCloser closer_;
  std::vector<KeyframeRecord> history_;  // complete records, for finish()
  std::vector<LoopClosure> closures_;    // for finish()
  std::vector<LoopClosure> unpublished_closures_;

  mutable std::mutex mutex_;  // guards everything below
  std::condition_variable work_;
  std::condition_variable done_;
  std::deque<QueuedJob> queue_;
  std::uint64_t pushed_ = 0, inserted_ = 0;
  bool busy_ = false, stop_ = false, closing_ = false;
  std::unique_ptr<MapSnapshot> published_;
  std::exception_ptr error_;
  std::thread thread_;  // last: starts after everything above exists
};

}  // namespace minemap::slam
