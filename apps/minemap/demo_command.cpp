// `minemap demo`: runs every stage on a simulated mine roadway and writes a report.

#include <spdlog/spdlog.h>

#include <memory>

#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/pipeline/run.hpp"
#include "minemap/sim/recording.hpp"

namespace minemap::app {

namespace fs = std::filesystem;

namespace {

struct DemoOptions {
  std::string out = "demo-output";
  int frames = 150;
  unsigned seed = 7;
  double length_m = 16.0;
  double dust = 0.0;
};

// Stage: a short simulated roadway recording with exact ground truth.
sim::RecordingConfig demo_recording(const DemoOptions& o) {
  sim::RecordingConfig config;
  config.preset = "demo";
  config.roadway.seed = o.seed;
  config.roadway.length_m = o.length_m;
  config.render.seed = o.seed;
  config.render.dust_density = o.dust;
  config.motion.seed = o.seed;
  config.motion.max_frames = o.frames;
  config.occupancy_resolution_m = 0.1;
  return config;
}

// The demo's vehicle: the small inspection robot of config/vehicles/inspection-robot.yaml,
// which fits the short demo roadway (a shuttle car is longer than what the camera sees).
io::VehicleConfig demo_vehicle() {
  io::VehicleConfig v;
  v.name = "inspection-robot";
  v.length_m = 1.8;
  v.width_m = 1.2;
  v.height_m = 1.4;
  v.margin_m = 0.15;
  v.ground_clearance_m = 0.25;
  v.max_slope_deg = 20.0;
  v.max_step_m = 0.25;
  v.min_turning_radius_m = 0.0;
  return v;
}

void run_demo(const DemoOptions& o) {
  const fs::path out = o.out;
  io::ensure_directory(out);
  spdlog::info("minemap demo -> {}", out.string());
  // The demo's own recording folder: regenerated on every demo.
  const fs::path recording = out / "recording";
  const sim::RecordingConfig config = demo_recording(o);
  sim::prepare_output_folder(recording, true);
  const sim::RecordingSummary summary = sim::write_recording(recording, config);
  spdlog::info("demo: simulated {} frames over {:.1f} m of roadway in {:.1f} s", summary.frames,
               summary.path_length_m, summary.render_seconds);

  pipeline::RunConfig run;
  run.dataset = recording;
  run.rig = io::read_rig_config(recording / "camera.yaml");
  run.out = out;
  run.force = true;  // the demo's folder: only the run's own files are replaced
  run.vehicle = demo_vehicle();
  const pipeline::RunResult result = pipeline::run_recording(run);
  const nlohmann::json& s = result.summary;
  const nlohmann::json& e = s["evaluation"];
  spdlog::info(
      "demo: APE {:.3f} m (SE(3) aligned); dense accuracy {:.3f} m, completeness {:.1f} %; "
      "free voxels in rock {}",
      e["ape_se3_m"]["rmse"].get<double>(), e["dense"].value("accuracy_mean_m", 0.0),
      100.0 * e["dense"].value("completeness", 0.0),
      e["occupancy"].value("free_in_solid", std::uint64_t{0}));
  const nlohmann::json& f = s["feasible"];
  spdlog::info("demo: feasible domain of '{}': {:.1f} m2, false feasible {} poses, recall {:.1f} %",
               run.vehicle->name, f["vehicle_feasible_area_m2"].get<double>(),
               f.value("false_feasible", std::uint64_t{0}),
               100.0 * f.value("feasible_recall", 0.0));
  spdlog::info("demo: open {}", fs::absolute(out / "report.html").string());
}

}  // namespace

void add_demo_command(CLI::App& root, Action& action) {
  auto options = std::make_shared<DemoOptions>();
  CLI::App* demo =
      root.add_subcommand("demo", "Run the pipeline on generated data and write a report");
  demo->add_option("--out", options->out, "Output folder")->capture_default_str();
  demo->add_option("--frames", options->frames, "Frames to generate")
      ->capture_default_str()
      ->check(CLI::Range(10, 10000));
  demo->add_option("--seed", options->seed, "Random seed")->capture_default_str();
  demo->add_option("--length", options->length_m, "Roadway length (m); frames end it earlier")
      ->capture_default_str()
      ->check(CLI::Range(10.0, 2000.0));
  demo->add_option("--dust", options->dust, "Dust density 0..1")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  demo->callback([options, &action] { action = [options] { run_demo(*options); }; });
}

}  // namespace minemap::app
