// `minemap sim roadway`: a simulated mine roadway recording with exact ground truth;
// `minemap sim scan`: a recording rendered through a scanned real drift.

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/sim/recording.hpp"
#include "minemap/sim/scan.hpp"

namespace minemap::app {

namespace {

struct SimOptions {
  std::string preset = "clear";
  std::string out;
  bool force = false;
  double length_m = 100.0;
  std::uint64_t seed = 7;
  std::optional<std::uint64_t> motion_seed;
  double dust = 0.0;
  std::string light = "lit";
  double texture_contrast = 1.0;
  std::string section = "auto";
  double width_m = 4.5;
  double height_m = 3.6;
  double junction_spacing_m = 45.0;
  double curve_fraction = 0.35;
  bool no_furniture = false;
  bool course = false;
  std::string mount = "vehicle";
  double speed_mps = 1.5;
  double rate_hz = 30.0;
  double laps = 1.0;
  double shake = 1.0;
  bool out_and_back = false;
  int frames = 0;
  int motion_blur = 1;
  double readout_s = 0.0;
  double depth_delay_s = 0.0;
  bool stereo = false;
  bool ir_pattern = false;
  double occupancy_m = 0.0;
  bool no_noise = false;
};

// The preset's conditions; flags given explicitly win over them.
void apply_preset(const std::string& preset, const CLI::App& cmd, sim::RecordingConfig& config) {
  auto given = [&cmd](const char* flag) { return cmd.count(flag) > 0; };
  if (preset == "dusty" && !given("--dust")) config.render.dust_density = 0.6;
  if (preset == "dark" && !given("--light")) config.render.lighting = sim::Lighting::kDark;
  if (preset == "weak-texture" && !given("--texture-contrast")) {
    config.render.texture_contrast = 0.05;
  }
  if (preset == "loop") config.roadway.layout = sim::LayoutKind::kLoop;
  if (preset == "feasible") {
    config.roadway.feasibility_course = true;
    if (!given("--length")) config.roadway.length_m = 55.0;
  }
}

sim::RecordingConfig recording_config(const SimOptions& o, const CLI::App& cmd) {
  sim::RecordingConfig c;
  c.preset = o.preset;
  c.roadway.seed = o.seed;
  c.roadway.length_m = o.length_m;
  c.roadway.section = o.section == "rect"   ? sim::SectionKind::kRectangular
                      : o.section == "arch" ? sim::SectionKind::kArched
                                            : sim::SectionKind::kFromSeed;
  c.roadway.width_m = o.width_m;
  c.roadway.height_m = o.height_m;
  c.roadway.junction_spacing_m = o.junction_spacing_m;
  c.roadway.curve_fraction = o.curve_fraction;
  c.roadway.furniture = !o.no_furniture;
  c.roadway.feasibility_course = o.course;
  c.motion.mount = o.mount == "handheld" ? sim::RigMount::kHandheld : sim::RigMount::kVehicle;
  c.motion.speed_mps = o.speed_mps;
  c.motion.rate_hz = o.rate_hz;
  c.motion.laps = o.laps;
  c.motion.shake = o.shake;
  c.motion.out_and_back = o.out_and_back;
  c.motion.max_frames = o.frames;
  c.motion_seed = o.motion_seed;
  c.render.seed = o.seed;
  c.render.dust_density = o.dust;
  c.render.lighting = o.light == "uneven" ? sim::Lighting::kUneven
                      : o.light == "dark" ? sim::Lighting::kDark
                                          : sim::Lighting::kLit;
  c.render.texture_contrast = o.texture_contrast;
  c.render.depth.noise = !o.no_noise;
  c.render.motion_blur_samples = o.motion_blur;
  c.render.color_readout_s = o.readout_s;
  c.render.depth_delay_s = o.depth_delay_s;
  c.stereo = o.stereo || o.ir_pattern;
  c.ir_pattern = o.ir_pattern;
  c.occupancy_resolution_m = o.occupancy_m;
  apply_preset(o.preset, cmd, c);
  return c;
}

namespace fs = std::filesystem;

// What `sim roadway` and `sim scan` write into their folder: --force replaces exactly these
// (frames named NNNNNN.png in the image folders, and the files beside them), and keeps
// everything else, folders included.
constexpr std::array<const char*, 8> kRecordingFiles = {
    "rgb.txt",     "depth.txt",     "left.txt",        "right.txt",
    "camera.yaml", "metadata.json", "occupancy.mmocc", "groundtruth.txt"};
constexpr std::array<const char*, 4> kFrameFolders = {"rgb", "depth", "left", "right"};

bool is_frame_name(const std::string& name) {
  return name.size() == 10 && name.substr(6) == ".png" &&
         std::all_of(name.begin(), name.begin() + 6, [](char c) { return c >= '0' && c <= '9'; });
}

// Refuses (InputError) a folder that is not empty unless force; with force, removes the files
// a previous recording wrote there, so that none of it outlives the new one.
void prepare_recording_folder(const fs::path& out, bool force) {
  if (fs::exists(out)) {
    if (!fs::is_directory(out)) throw InputError(at_file(out, "exists and is not a folder"));
    if (!fs::is_empty(out) && !force) {
      throw InputError(at_file(out, "output folder exists and is not empty (use --force)"));
    }
    for (const char* file : kRecordingFiles) {
      if (fs::is_regular_file(out / file)) fs::remove(out / file);
    }
    for (const char* folder : kFrameFolders) {
      if (!fs::is_directory(out / folder)) continue;
      std::vector<fs::path> frames;
      for (const fs::directory_entry& e : fs::directory_iterator(out / folder)) {
        if (e.is_regular_file() && is_frame_name(e.path().filename().string())) {
          frames.push_back(e.path());
        }
      }
      for (const fs::path& frame : frames) fs::remove(frame);
    }
  }
  io::ensure_directory(out);
}

constexpr const char* kForceHelp =
    "Write into a non-empty folder: first remove what a recording writes there (NNNNNN.png "
    "frames in rgb/, depth/, left/, right/; rgb.txt, depth.txt, left.txt, right.txt, "
    "groundtruth.txt, camera.yaml, metadata.json, occupancy.mmocc); everything else is kept";

void run_roadway(const SimOptions& o, const CLI::App& cmd) {
  if (o.frames < 0) throw InputError("--frames " + std::to_string(o.frames) + ": must be >= 0");
  if (o.occupancy_m < 0.0) throw InputError("--occupancy: resolution must be positive");
  const sim::RecordingConfig config = recording_config(o, cmd);
  config.roadway.validate();
  config.render.validate();
  config.motion.validate();
  prepare_recording_folder(o.out, o.force);
  const sim::RecordingSummary s = sim::write_recording(o.out, config);
  spdlog::info("sim: wrote {} frames ({:.1f} s, {:.1f} m path) to {}", s.frames, s.duration_s,
               s.path_length_m, o.out);
}

struct ScanOptions {
  std::string cloud;
  std::string out;
  bool force = false;
  int frames = 300;
  std::uint64_t seed = 7;
  double speed_mps = 1.5;
  double voxel_m = 0.05;
  double dust = 0.0;
  bool no_noise = false;
};

sim::ScanRecordingConfig scan_config(const ScanOptions& o) {
  sim::ScanRecordingConfig config;
  config.cloud = o.cloud;
  config.scan.voxel_m = o.voxel_m;
  config.motion.speed_mps = o.speed_mps;
  config.motion.max_frames = o.frames;
  config.render.seed = o.seed;
  config.render.depth.noise = !o.no_noise;
  config.render.dust_density = o.dust;
  return config;
}

void run_scan(const ScanOptions& o) {
  if (o.frames < 0) throw InputError("--frames " + std::to_string(o.frames) + ": must be >= 0");
  const sim::ScanRecordingConfig config = scan_config(o);
  config.render.validate();
  config.scan.validate();
  config.motion.validate();
  if (!std::filesystem::is_regular_file(o.cloud)) {
    throw InputError(at_file(o.cloud, "no such point cloud file"));
  }
  prepare_recording_folder(o.out, o.force);
  const sim::RecordingSummary s = sim::write_scan_recording(o.out, config);
  spdlog::info("sim scan: wrote {} frames ({:.1f} s, {:.1f} m path) to {}", s.frames, s.duration_s,
               s.path_length_m, o.out);
}

void add_scan_command(CLI::App& sim, Action& action) {
  auto o = std::make_shared<ScanOptions>();
  CLI::App* cmd = sim.add_subcommand(
      "scan", "Real drift: TUM RGB-D recording rendered through a LiDAR scan (PCD)");
  cmd->add_option("--cloud", o->cloud, "The scanned drift (PCD)")->required();
  cmd->add_option("--out", o->out, "Output folder (must be empty unless --force)")->required();
  cmd->add_flag("--force", o->force, kForceHelp);
  cmd->add_option("--frames", o->frames, "At most this many frames (0: the whole drift)")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Seed of the texture and noise")->capture_default_str();
  cmd->add_option("--speed", o->speed_mps, "Camera speed along the drift, m/s")
      ->capture_default_str();
  cmd->add_option("--voxel", o->voxel_m, "Voxel grid of the render cloud, m")
      ->capture_default_str();
  cmd->add_option("--dust", o->dust, "Dust density 0..1 (haze, near returns, dropouts)")
      ->capture_default_str();
  cmd->add_flag("--no-noise", o->no_noise, "Ideal depth (no sensor noise or dropouts)");
  cmd->callback([o, &action] { action = [o] { run_scan(*o); }; });
}

}  // namespace

void add_sim_command(CLI::App& root, Action& action) {
  CLI::App* sim = root.add_subcommand("sim", "Simulated mine roadway recordings with ground truth");
  sim->require_subcommand(1);
  auto o = std::make_shared<SimOptions>();
  CLI::App* cmd = sim->add_subcommand(
      "roadway", "Procedural coal-mine roadway: TUM RGB-D recording, poses, occupancy");
  cmd->add_option("--out", o->out, "Output folder (must be empty unless --force)")->required();
  cmd->add_flag("--force", o->force, kForceHelp);
  cmd->add_option("--preset", o->preset, "Conditions preset")
      ->check(CLI::IsMember({"clear", "dusty", "dark", "weak-texture", "loop", "feasible"}))
      ->capture_default_str();
  cmd->add_option("--length", o->length_m, "Main roadway length, m (loop: each leg)")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Seed of the world, motion and noise")->capture_default_str();
  cmd->add_option("--motion-seed", o->motion_seed,
                  "Seed of the rig's sway, bounce and wobble only (default: --seed): the same "
                  "world driven again on another path, e.g. for a localization-only pass");
  cmd->add_option("--dust", o->dust, "Dust density 0..1")->capture_default_str();
  cmd->add_option("--light", o->light, "Lighting")
      ->check(CLI::IsMember({"lit", "uneven", "dark"}))
      ->capture_default_str();
  cmd->add_option("--texture-contrast", o->texture_contrast, "Rock texture contrast 0..1")
      ->capture_default_str();
  cmd->add_option("--section", o->section, "Cross-section")
      ->check(CLI::IsMember({"rect", "arch", "auto"}))
      ->capture_default_str();
  cmd->add_option("--width", o->width_m, "Roadway width, m")->capture_default_str();
  cmd->add_option("--height", o->height_m, "Roadway height, m")->capture_default_str();
  cmd->add_option("--curve-fraction", o->curve_fraction,
                  "Share of the main roadway in curves (0: straight)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--junction-spacing", o->junction_spacing_m, "Mean junction spacing, m (0: none)")
      ->capture_default_str();
  cmd->add_flag("--no-furniture", o->no_furniture, "No pipes, rails, piles or obstacles");
  cmd->add_flag("--course", o->course,
                "The feasibility course: narrow section, low roof, blocked branch, ramp, step "
                "(length >= 54 m)");
  cmd->add_option("--mount", o->mount, "Camera rig")
      ->check(CLI::IsMember({"vehicle", "handheld"}))
      ->capture_default_str();
  cmd->add_option("--speed", o->speed_mps, "Rig speed, m/s")->capture_default_str();
  cmd->add_option("--laps", o->laps,
                  "The loop layout: times round the loop (1.25 goes on a quarter past the start)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 100.0));
  cmd->add_option("--shake", o->shake,
                  "Turn rate of the rig's yaw/pitch/roll wobble, times the ordinary one (5 with "
                  "--mount handheld: several degrees per frame, as TUM fr1_rpy)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 20.0));
  cmd->add_option("--rate", o->rate_hz, "Frame rate, Hz")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 120.0));
  cmd->add_flag("--out-and-back", o->out_and_back, "Drive to the end, turn, drive back");
  cmd->add_option("--frames", o->frames, "At most this many frames (0: whole route)")
      ->capture_default_str();
  cmd->add_option("--motion-blur", o->motion_blur, "RGB samples per frame for motion blur (1: off)")
      ->capture_default_str();
  cmd->add_option("--readout", o->readout_s,
                  "Rolling shutter of the colour camera: seconds from the first row's exposure "
                  "to the last's, row v at (v - rows/2)/rows x readout after the frame's stamp, "
                  "each row rendered at its own pose (0: global shutter; TUM fr1's Kinect: "
                  "0.024); camera.yaml's color_readout_s says it")
      ->capture_default_str();
  cmd->add_option("--depth-delay", o->depth_delay_s,
                  "Depth (and stereo pair) taken this many seconds after the colour image, at "
                  "the pose of that time, depth.txt stamped so (0: synchronized; TUM fr1: up to "
                  "0.017); camera.yaml then says depth_synchronized: 0. Keep it under half a "
                  "frame interval, or depth.txt associates with the next colour frame")
      ->capture_default_str();
  cmd->add_flag("--stereo", o->stereo, "Also write the rectified mono pair (left/, right/)");
  cmd->add_flag("--ir-pattern", o->ir_pattern, "Project the IR dot pattern on the stereo pair");
  cmd->add_flag("--no-noise", o->no_noise, "Ideal depth (no disparity noise or quantization)");
  cmd->add_option("--occupancy", o->occupancy_m,
                  "Write occupancy.mmocc at this resolution, m (0: none)")
      ->capture_default_str();
  cmd->callback([o, cmd, &action] { action = [o, cmd] { run_roadway(*o, *cmd); }; });
  add_scan_command(*sim, action);
}

}  // namespace minemap::app
