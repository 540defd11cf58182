// `minemap slam`: RGB-D SLAM on a TUM-layout recording; writes the trajectory, keyframes,
// per-frame tracking report and the sparse map.

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <thread>

#include "bag_support.hpp"
#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/ply.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/slam/map_file.hpp"
#include "minemap/slam/system.hpp"

namespace minemap::app {

namespace fs = std::filesystem;

namespace {

struct SlamOptions {
  std::string dataset, camera, out;
  std::size_t max_frames = 0;
  int features = 1000;
  double stereo_weight = -1.0;  // unset: from the camera (slam::stereo_weight_for)
  bool threaded = false;
  bool realtime = false;  // feed frames at their time stamps' pace
  double clahe_below_mean = 0.0;
  bool no_triangulation = false;
  bool no_loop_closing = false;
  double edge_depth_jump = 0.0;
  bool no_dust_filter = false;
  std::size_t min_keyframe_gap = slam::TrackingConfig{}.min_frames_between_keyframes;
  double readout_s = -1.0;  // unset: the rig's color_readout_s
  double max_keyframe_rotation_deg = slam::TrackingConfig{}.max_keyframe_rotation_deg;
  std::string save, load;  // SLAM map files (slam/map_file.hpp)
  std::string vocabulary;  // a fixed vocabulary file (minemap vocab train)
  bool localize_only = false;
  BagOptions bag;  // --bag instead of --dataset
};

// How the run kept pace with the recording's clock (--realtime).
struct Pacing {
  bool realtime = false;
  std::vector<double> late_ms;  // per frame: processing started this long after it was due
};

nlohmann::json report_json(const slam::FrameReport& r) {
  return {{"index", r.index},
          {"timestamp", r.timestamp_s},
          {"state", slam::to_string(r.state)},
          {"features", r.features},
          {"features_with_depth", r.features_with_depth},
          {"dust_specks", r.dust_specks},
          {"rejected_on_dust", r.rejected_on_dust},
          {"contrast_normalized", r.contrast_normalized},
          {"inliers", r.inliers},
          {"keyframe", r.new_keyframe},
          {"keyframe_declined", r.keyframe_declined},
          {"loop_closed", r.loop_closed},
          {"waited_for_mapping", r.waited_for_mapping},
          {"ms",
           {{"extraction", r.times.extraction_ms},
            {"frame_to_frame", r.times.frame_to_frame_ms},
            {"relocalization", r.times.relocalization_ms},
            {"local_map", r.times.local_map_ms},
            {"local_mapping", r.times.local_mapping_ms},
            {"total", r.total_ms}}}};
}

double milliseconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::nth_element(values.begin(), values.begin() + static_cast<long>(values.size() / 2),
                   values.end());
  return values[values.size() / 2];
}

// The mapping stage of the threaded mode: did it keep up?
nlohmann::json mapping_json(const slam::SlamSystem& system, const Pacing& pacing) {
  const slam::MappingStageSummary m = slam::summarize_mapping_stage(system);
  const auto late = std::count_if(pacing.late_ms.begin(), pacing.late_ms.end(),
                                  [](double ms) { return ms > 1000.0 / 30.0; });
  return {{"keyframes_mapped", m.keyframes_mapped},
          {"keyframes_declined", m.keyframes_declined},
          {"frames_waited_for_mapping", m.frames_waited_for_mapping},
          {"max_queue_length", m.max_queue_length},
          {"median_wait_ms", m.median_wait_ms},
          {"max_wait_ms", m.max_wait_ms},
          {"median_new_points_ready_ms", m.median_new_points_ready_ms},
          {"max_new_points_ready_ms", m.max_new_points_ready_ms},
          {"keyframes_not_refined", m.keyframes_not_refined},
          {"adjustments_stopped_early", m.adjustments_stopped_early},
          {"median_mapping_ms", m.median_mapping_ms},
          {"max_mapping_ms", m.max_mapping_ms},
          {"median_snapshot_ms", m.median_snapshot_ms},
          {"frames_late_over_one_period", pacing.realtime ? late : 0},
          {"median_late_ms", median(pacing.late_ms)}};
}

nlohmann::json loops_json(const slam::SlamSystem& system) {
  nlohmann::json loops = nlohmann::json::array();
  for (const slam::LoopClosure& c : system.loop_closures()) {
    const Eigen::Vector3d t = c.current_from_loop.translation();
    const Eigen::Quaterniond q = c.current_from_loop.rotation();
    loops.push_back({{"frame", c.frame_index},
                     {"loop_frame", c.loop_frame_index},
                     {"current_from_loop", {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()}},
                     {"keyframe", c.current},
                     {"loop_keyframe", c.loop},
                     {"inliers", c.verification.inliers},
                     {"fused_points", c.fused_points},
                     {"correction_m", c.correction_m},
                     {"correction_deg", c.correction_deg},
                     {"keyframes_moved", c.moved.size()},
                     {"correction_ms", c.correction_ms},
                     {"fusion_ms", c.fusion_ms},
                     {"pose_graph_ms", c.pose_graph_ms},
                     {"pose_graph_keyframes", c.pose_graph_keyframes},
                     {"pose_graph_edges", c.pose_graph_edges},
                     {"detection_ms", c.detection_ms}});
  }
  return loops;
}

nlohmann::json summary_json(std::span<const slam::FrameReport> reports,
                            const slam::SlamSystem& system, const Pacing& pacing) {
  std::map<std::string, int> states;
  std::vector<double> tracking_ms, total_ms;
  int refused = 0;
  for (const slam::FrameReport& r : reports) {
    ++states[slam::to_string(r.state)];
    refused += r.relocalizations_refused;
    tracking_ms.push_back(r.times.extraction_ms + r.times.frame_to_frame_ms +
                          r.times.relocalization_ms + r.times.local_map_ms);
    total_ms.push_back(r.total_ms);
  }
  return {{"frames", reports.size()},
          {"states", states},
          {"keyframes", system.map().keyframes().size()},
          {"map_points", system.map().points().size()},
          {"loop_closures", loops_json(system)},
          {"relocalizations_refused", refused},
          {"median_tracking_ms", median(tracking_ms)},
          {"median_total_ms", median(total_ms)},
          {"threaded", system.threaded()},
          {"realtime", pacing.realtime},
          {"mapping_stage", system.threaded() ? mapping_json(system, pacing) : nlohmann::json()}};
}

// What the run took from the camera, so that a wrong camera shows in the report.
nlohmann::json camera_json(const std::string& source, const io::RigConfig& rig,
                           const slam::SlamConfig& config) {
  const PinholeCamera& c = rig.color_camera();
  return {{"source", source},
          {"fx", c.fx},
          {"fy", c.fy},
          {"cx", c.cx},
          {"cy", c.cy},
          {"depth_scale", rig.depth_scale},
          {"depth_synchronized", rig.depth_synchronized},
          {"stereo_weight", config.rgbd.stereo_weight},
          {"readout_s", config.rolling_shutter_readout_s}};
}

// The frames of this run a report covers: all of them, or (a localization-only pass, a product
// of its own whose recording may repeat the loaded run's time stamps) those after the loaded
// run's.
struct RunFrames {
  std::size_t reports_before = 0, poses_before = 0;
  [[nodiscard]] std::span<const slam::FrameReport> reports(const slam::SlamSystem& system) const {
    return std::span<const slam::FrameReport>(system.reports()).subspan(reports_before);
  }
};

void write_outputs(const fs::path& out, const slam::SlamSystem& system, const Pacing& pacing,
                   const nlohmann::json& camera, RunFrames run) {
  io::ensure_directory(out);
  Trajectory trajectory = system.trajectory();
  trajectory.erase(trajectory.begin(),
                   trajectory.begin() + static_cast<std::ptrdiff_t>(run.poses_before));
  io::write_tum_trajectory(out / "trajectory.txt", trajectory);
  io::write_tum_trajectory(out / "keyframes.txt", system.keyframe_trajectory());
  nlohmann::json frames = nlohmann::json::array();
  for (const slam::FrameReport& r : run.reports(system)) frames.push_back(report_json(r));
  nlohmann::json document = {{"summary", summary_json(run.reports(system), system, pacing)},
                             {"frames", frames}};
  document["summary"]["camera"] = camera;
  io::write_text_atomically(out / "tracking.json", document.dump(1) + "\n");
  io::write_ply(out / "map.ply", system.sparse_map());
}

// A TUM folder (--dataset) or a rosbag (--bag), and its camera.
OpenedRecording open_recording(const SlamOptions& o) {
  if (!o.bag.bag.empty()) return open_bag(o.bag, o.camera);
  OpenedRecording opened;
  opened.rig = recording_rig(o.camera, o.dataset);
  opened.recording = std::make_unique<io::TumDataset>(
      io::TumDataset::open(o.dataset, {0.02, opened.rig.depth_scale}));
  opened.camera_source = o.camera.empty() ? recording_camera_file(o.dataset).string() : o.camera;
  return opened;
}

void run_slam(const SlamOptions& o) {
  const OpenedRecording opened = open_recording(o);
  const io::RigConfig& rig = opened.rig;
  const io::RgbdRecording& dataset = *opened.recording;
  // The output folder is made only when there is something to write: a run refused on its
  // input leaves none behind. Something else in its way is refused before the long run.
  if (fs::exists(o.out) && !fs::is_directory(o.out)) {
    throw InputError(at_file(o.out, "exists and is not a folder"));
  }
  if (!o.save.empty()) {
    const fs::path folder = fs::path(o.save).parent_path();
    if (fs::is_directory(o.save) || (!folder.empty() && !fs::is_directory(folder))) {
      throw InputError(at_file(o.save, "cannot be written: a folder, or in no folder"));
    }
  }
  slam::SlamConfig config;
  config.orb.features = o.features;
  config.rgbd.stereo_weight =
      o.stereo_weight >= 0.0 ? o.stereo_weight : slam::stereo_weight_for(rig.depth_synchronized);
  config.threaded = o.threaded;
  config.clahe_below_mean = o.clahe_below_mean;
  config.local_mapping.triangulate = !o.no_triangulation;
  config.loop_closing.enabled = !o.no_loop_closing;
  config.rgbd.edge_depth_jump = o.edge_depth_jump;
  config.rgbd.dust_filter.enabled = !o.no_dust_filter;
  config.tracking.min_frames_between_keyframes = o.min_keyframe_gap;
  config.tracking.max_keyframe_rotation_deg = o.max_keyframe_rotation_deg;
  config.rolling_shutter_readout_s = o.readout_s >= 0.0 ? o.readout_s : rig.color_readout_s;
  config.localize_only = o.localize_only;
  if (!o.vocabulary.empty()) {
    config.index.fixed =
        std::make_shared<const slam::TrainedVocabulary>(slam::read_vocabulary_file(o.vocabulary));
    spdlog::info("vocabulary: {} ({} words)", o.vocabulary, config.index.fixed->tree.words);
  }
  const auto load_start = std::chrono::steady_clock::now();
  const std::unique_ptr<slam::SlamSystem> owner =
      o.load.empty() ? std::make_unique<slam::SlamSystem>(rig.color_camera(), config)
                     : slam::SlamSystem::load(o.load, rig.color_camera(), config);
  slam::SlamSystem& system = *owner;
  if (!o.load.empty()) {
    spdlog::info("slam: loaded {} in {:.1f} ms: {} keyframes, {} points, {} frames before", o.load,
                 milliseconds_since(load_start), system.map().keyframes().size(),
                 system.map().points().size(), system.reports().size());
  }
  const RunFrames run = o.localize_only
                            ? RunFrames{system.reports().size(), system.trajectory().size()}
                            : RunFrames{};
  const std::size_t frames =
      o.max_frames > 0 ? std::min(o.max_frames, dataset.size()) : dataset.size();
  const auto start = std::chrono::steady_clock::now();
  Pacing pacing{o.realtime, {}};
  for (std::size_t i = 0; i < frames; ++i) {
    const io::RgbdFrame frame = dataset.load(i);
    const PinholeCamera& camera = rig.color_camera();
    if (frame.rgb.cols != camera.width || frame.rgb.rows != camera.height) {
      throw InputError(at_file(dataset.frame_origin(i), "is " + std::to_string(frame.rgb.cols) +
                                                            "x" + std::to_string(frame.rgb.rows) +
                                                            ", the camera is " +
                                                            std::to_string(camera.width) + "x" +
                                                            std::to_string(camera.height)));
    }
    if (o.realtime) {
      const auto due =
          start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>(frame.timestamp_s - dataset.timestamp(0)));
      std::this_thread::sleep_until(due);
      pacing.late_ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - due)
              .count());
    }
    const slam::FrameReport r = system.process(frame);
    if (r.state == slam::TrackingState::kLost) {
      spdlog::warn("frame {} ({:.6f}): tracking lost", i, r.timestamp_s);
    }
    if ((i + 1) % 25 == 0 || i + 1 == frames) {
      spdlog::info("slam: frame {}/{}  {}  inliers {}  keyframes {}  points {}  {:.1f} ms", i + 1,
                   frames, slam::to_string(r.state), r.inliers, system.map().keyframes().size(),
                   system.map().points().size(), r.total_ms);
    }
  }
  system.finish();
  write_outputs(o.out, system, pacing, camera_json(opened.camera_source, rig, config), run);
  if (!o.save.empty()) {
    const auto save_start = std::chrono::steady_clock::now();
    system.save(o.save);
    spdlog::info("slam: map saved to {} in {:.1f} ms ({} bytes)", o.save,
                 milliseconds_since(save_start), fs::file_size(o.save));
  }
  const nlohmann::json summary = summary_json(run.reports(system), system, pacing);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  spdlog::info("slam: {} frames in {:.1f} s, states {}, {} keyframes, {} points -> {}", frames,
               seconds, summary["states"].dump(), summary["keyframes"].get<std::size_t>(),
               summary["map_points"].get<std::size_t>(), o.out);
  if (system.map().keyframes().empty()) {
    throw InputError(
        at_file(dataset.source(), "no frame had enough features with depth to start the map"));
  }
}

}  // namespace

void add_slam_command(CLI::App& root, Action& action) {
  auto options = std::make_shared<SlamOptions>();
  CLI::App* sub = root.add_subcommand(
      "slam", "RGB-D SLAM (ORB features, tracking, local mapping, relocalization)");
  CLI::Option* dataset =
      sub->add_option("--dataset", options->dataset,
                      std::string("TUM RGB-D folder (rgb.txt, depth.txt, rgb/, depth/)") +
                          (bags_supported() ? "; required unless --bag" : ""));
  add_bag_options(*sub, options->bag, dataset);
  sub->add_option("--camera", options->camera, camera_option_help());
  sub->add_option("--out", options->out, "Output folder")->required();
  sub->add_option("--max-frames", options->max_frames, "Process only the first N frames (0: all)");
  sub->add_option("--features", options->features, "ORB features per frame")
      ->capture_default_str()
      ->check(CLI::Range(100, 20000));
  sub->add_option("--stereo-weight", options->stereo_weight,
                  "Weight of the virtual-stereo (depth) residual; default from the camera: 1 "
                  "when its depth is taken with the colour image, 0.1 when not "
                  "(depth_synchronized: 0, as the Kinect of tum-fr1)")
      ->check(CLI::Range(0.0, 10.0));
  sub->add_flag("--threaded", options->threaded,
                "Local mapping on its own thread (not deterministic; default: one thread, "
                "every frame in order)");
  sub->add_flag("--realtime", options->realtime,
                "Feed frames at the pace of their time stamps, as a live camera would");
  sub->add_option("--clahe-below", options->clahe_below_mean,
                  "Contrast-normalize (CLAHE) frames whose mean grey level is below this "
                  "(0: never, 256: always)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 256.0));
  sub->add_option("--edge-depth-jump", options->edge_depth_jump,
                  "Keypoints whose depths within 2 px differ by more than this share keep no "
                  "depth (occluding edges; 0: off, 0.05 fixes the simulated roadways' 1 % scale "
                  "error, docs/slam.md)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  sub->add_flag("--no-loop-closing", options->no_loop_closing,
                "No loop detection or correction (it is on by default)");
  sub->add_flag("--no-triangulation", options->no_triangulation,
                "Map points from depth only, none by two-view triangulation between covisible "
                "keyframes");
  sub->add_option("--min-keyframe-gap", options->min_keyframe_gap,
                  "Frames after a keyframe during which only a badly tracked frame makes "
                  "another (emulates busy local mapping; 0: every frame may)")
      ->capture_default_str();
  sub->add_option("--max-keyframe-rotation", options->max_keyframe_rotation_deg,
                  "A frame turned more than this many degrees since the previous one makes a "
                  "keyframe only when tracking is critical (blur, misregistered depth); the "
                  "next slower frame makes it instead (0: no limit)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 180.0));
  sub->add_option("--readout", options->readout_s,
                  "Rolling-shutter readout of the colour camera, first to last row [s]; "
                  "default: the camera's color_readout_s (tum-fr1: 0.024; 0: global shutter)")
      ->check(CLI::Range(0.0, 0.999));
  sub->add_flag("--no-dust-filter", options->no_dust_filter,
                "Keep keypoints on isolated near depth specks (airborne dust)");
  sub->add_option("--vocabulary", options->vocabulary,
                  "A fixed vocabulary (minemap vocab train) for relocalization and loop closing "
                  "from the first keyframe on (default: one trained on the run's first 20 "
                  "keyframes)");
  CLI::Option* load =
      sub->add_option("--load", options->load,
                      "Go on from a SLAM map file saved by --save (same camera; the trajectory "
                      "and reports continue its frames, except with --localize-only)")
          ->excludes("--threaded");
  sub->add_option("--save", options->save,
                  "Write the SLAM state (map, index, tracking) to this file at the end");
  sub->add_flag("--localize-only", options->localize_only,
                "Track against the loaded map without changing it: no keyframes, no local "
                "mapping (needs --load); trajectory.txt and tracking.json hold this pass's "
                "frames only")
      ->needs(load);
  sub->callback([options, &action]() {
    require_recording(options->dataset, options->bag.bag, bags_supported());
    if (options->bag.bag.empty()) require_camera(options->camera, options->dataset);
    action = [options]() { run_slam(*options); };
  });
}

}  // namespace minemap::app
