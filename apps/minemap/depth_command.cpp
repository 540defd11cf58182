// `minemap depth stereo|filter`: depth from stereo recordings and multi-stage depth filtering,
// both writing the TUM RGB-D layout so that slam/run/cloud read the result.

#include <spdlog/spdlog.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <type_traits>
#include <variant>

#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/core/error.hpp"
#include "minemap/depth/depth_stream.hpp"
#include "minemap/depth/filters.hpp"
#include "minemap/depth/stereo_depth.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/camera_config.hpp"
#include "minemap/io/image_io.hpp"
#include "minemap/io/image_sequence.hpp"
#include "minemap/io/staged_folder.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/pipeline/stereo_recording.hpp"

namespace minemap::app {

namespace fs = std::filesystem;

namespace {

// Flags of every filter stage; --filters names the stages and their order.
struct FilterOptions {
  std::string chain;  // empty: none
  depth::MedianConfig median;
  depth::TemporalConfig temporal;
  depth::SpatialConfig spatial;
  depth::RangeConfig range;
  depth::SpeckleConfig speckle;
};

// Each stage flag and the stage it configures.
const std::vector<std::pair<std::string, std::string>> kStageFlags = {
    {"--median", "median"},       {"--temporal-alpha", "temporal"}, {"--persistence", "temporal"},
    {"--max-hole", "spatial"},    {"--min-depth", "range"},         {"--max-depth", "range"},
    {"--speckle-size", "speckle"}};

// The stage of the same kind as `stage`, configured by the flags.
depth::FilterStage configured(const depth::FilterStage& stage, const FilterOptions& o) {
  return std::visit(
      [&](const auto& config) -> depth::FilterStage {
        using Config = std::decay_t<decltype(config)>;
        if constexpr (std::is_same_v<Config, depth::MedianConfig>) {
          return o.median;
        } else if constexpr (std::is_same_v<Config, depth::TemporalConfig>) {
          return o.temporal;
        } else if constexpr (std::is_same_v<Config, depth::SpatialConfig>) {
          return o.spatial;
        } else if constexpr (std::is_same_v<Config, depth::RangeConfig>) {
          return o.range;
        } else {
          static_assert(std::is_same_v<Config, depth::SpeckleConfig>);
          return o.speckle;
        }
      },
      stage);
}

// Every stage, named or from "default", takes the flag values (whose defaults are the
// library's). Throws CLI::ValidationError on an unknown stage name.
std::vector<depth::FilterStage> parse_chain(const FilterOptions& o) {
  std::vector<depth::FilterStage> stages;
  std::stringstream list(o.chain);
  std::string name;
  while (std::getline(list, name, ',')) {
    if (name == "median")
      stages.emplace_back(o.median);
    else if (name == "temporal")
      stages.emplace_back(o.temporal);
    else if (name == "spatial")
      stages.emplace_back(o.spatial);
    else if (name == "range")
      stages.emplace_back(o.range);
    else if (name == "speckle")
      stages.emplace_back(o.speckle);
    else if (name == "default") {
      for (const depth::FilterStage& s : depth::default_chain()) stages.push_back(configured(s, o));
    } else {
      throw CLI::ValidationError("--filters", "unknown stage '" + name +
                                                  "' (stages: median, temporal, spatial, range, "
                                                  "speckle, default)");
    }
  }
  return stages;
}

// A stage flag the user gave must take effect: refused (usage error) when its stage is not in
// the chain, so that `--median 3` without a median stage is not silently dropped.
void check_filter_flags(const CLI::App& c, const FilterOptions& o) {
  const std::vector<depth::FilterStage> stages = parse_chain(o);
  for (const auto& entry : kStageFlags) {
    const std::string& flag = entry.first;
    const std::string& stage = entry.second;
    if (c.count(flag) == 0) continue;
    const bool used = std::any_of(stages.begin(), stages.end(), [&](const depth::FilterStage& s) {
      return depth::stage_name(s) == stage;
    });
    if (!used) {
      throw CLI::ValidationError(
          flag, "has no effect: stage '" + stage + "' is not in --filters '" + o.chain + "'");
    }
  }
  if (c.count("--min-depth") + c.count("--max-depth") > 0 && !(o.range.min_m < o.range.max_m)) {
    throw CLI::ValidationError("--min-depth", "must be below --max-depth");
  }
}

void add_filter_options(CLI::App& c, FilterOptions& o, const std::string& default_chain) {
  o.chain = default_chain;
  c.add_option(
       "--filters", o.chain,
       "Comma-separated stages in order: median, temporal, spatial, range, speckle, default "
       "(= range,median,speckle,temporal,spatial); empty: none. Each stage flag below applies "
       "to its stage, named or in default, and is refused when its stage is not in the chain")
      ->capture_default_str();
  c.add_option("--median", o.median.kernel, "Median kernel (3 or 5)")
      ->capture_default_str()
      ->check(CLI::IsMember({3, 5}));
  c.add_option("--temporal-alpha", o.temporal.alpha, "Temporal: weight of the new frame (0, 1]")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 1.0));
  c.add_option("--persistence", o.temporal.persistence_frames,
               "Temporal: frames a missing pixel keeps its value")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c.add_option("--max-hole", o.spatial.max_hole_px, "Spatial: widest hole filled [px]")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c.add_option("--min-depth", o.range.min_m, "Range: nearest depth kept [m]")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  c.add_option("--max-depth", o.range.max_m, "Range: farthest depth kept [m]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c.add_option("--speckle-size", o.speckle.max_size_px, "Speckle: largest region removed [px]")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
}

void copy_file_atomically(const fs::path& from, const fs::path& to) {
  std::ifstream in(from, std::ios::binary);
  if (!in) throw InputError(at_file(from, "cannot read"));
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  io::ensure_directory(to.parent_path());
  io::write_atomically(to, [&](std::ostream& out) {
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  });
}

struct StereoOptions {
  std::string left, right, rig, out, times;
  double fps = 30.0;
  depth::StereoDepthConfig config;
  FilterOptions filters;
};

void run_stereo(const StereoOptions& o) {
  pipeline::StereoRecordingConfig config;
  config.left = o.left;
  config.right = o.right;
  config.times = o.times;
  config.fps = o.fps;
  config.rig = io::read_rig_config(o.rig);
  if (!config.rig.stereo)
    throw InputError(at_file(o.rig, "key 'stereo' is missing: no stereo pair to rectify"));
  config.stereo = o.config;
  config.filters = parse_chain(o.filters);
  config.out = o.out;
  const pipeline::StereoRecordingResult r = pipeline::stereo_to_rgbd(config);
  spdlog::info(
      "{} stereo pairs (times from {}) -> {} (baseline {:.4f} m, fx {:.2f}), {:.1f}% valid "
      "pixels, {:.1f} frames/s",
      r.frames, r.timed_by, o.out, r.baseline_m, r.depth_camera.fx, 100.0 * r.valid_fraction,
      static_cast<double>(r.frames) / r.seconds);
}

struct FilterCommandOptions {
  std::string dataset, out, rig;
  FilterOptions filters;
};

void run_filter(const FilterCommandOptions& o) {
  const fs::path in = o.dataset;
  if (fs::exists(o.out) && fs::equivalent(in, o.out))
    throw InputError(at_file(o.out, "--out must differ from --dataset"));
  // The depth scale: --camera, else the recording's camera.yaml, else TUM's 5000 per metre.
  const double scale = !o.rig.empty() || fs::exists(recording_camera_file(in))
                           ? recording_rig(o.rig, in).depth_scale
                           : io::TumDatasetConfig{}.depth_scale;
  const std::vector<io::TumListEntry> depth_list = io::read_tum_list(in / "depth.txt");
  if (depth_list.empty()) throw InputError(at_file(in / "depth.txt", "lists no depth images"));
  depth::DepthFilterChain chain(parse_chain(o.filters));
  io::StagedFolder staged(o.out);  // moved into place once every frame is written
  const fs::path& out = staged.path();
  std::ostringstream list;
  list << "# depth filtered by minemap: " << o.filters.chain << "\n# timestamp filename\n";
  double before = 0.0, after = 0.0;
  for (const io::TumListEntry& entry : depth_list) {
    const cv::Mat depth_m = io::read_depth_png(in / entry.relative_path, scale);
    const cv::Mat filtered = chain.apply(depth_m);
    before += cv::countNonZero(depth_m) / static_cast<double>(depth_m.total());
    after += cv::countNonZero(filtered) / static_cast<double>(filtered.total());
    io::ensure_directory((out / entry.relative_path).parent_path());
    io::write_image(out / entry.relative_path, io::depth_to_u16(filtered, scale));
    list << cv::format("%.6f", entry.timestamp_s) << " " << entry.relative_path << "\n";
  }
  io::write_text_atomically(out / "depth.txt", list.str());
  // The rest of the recording is carried over unchanged.
  if (fs::exists(in / "rgb.txt")) {
    copy_file_atomically(in / "rgb.txt", out / "rgb.txt");
    for (const io::TumListEntry& entry : io::read_tum_list(in / "rgb.txt")) {
      copy_file_atomically(in / entry.relative_path, out / entry.relative_path);
    }
  }
  for (const char* extra : {"groundtruth.txt", "camera.yaml", "rig.yaml"}) {
    if (fs::exists(in / extra)) copy_file_atomically(in / extra, out / extra);
  }
  staged.commit();
  const auto n = static_cast<double>(depth_list.size());
  spdlog::info("{} depth images filtered ({}): valid pixels {:.1f}% -> {:.1f}% -> {}",
               depth_list.size(), o.filters.chain, 100.0 * before / n, 100.0 * after / n, o.out);
}

void add_matcher_options(CLI::App& c, depth::StereoMatcherConfig& m) {
  c.add_option("--num-disparities", m.num_disparities,
               "Disparity search range [px], multiple of 16")
      ->capture_default_str();
  c.add_flag("--extended", m.extended_disparity,
             "Extended disparity: double the range for close objects");
  c.add_option("--block", m.block_size, "Matching block size (odd)")->capture_default_str();
  c.add_option("--uniqueness", m.uniqueness_ratio, "Confidence: uniqueness ratio [%]")
      ->capture_default_str();
  c.add_option("--subpixel", m.subpixel_levels, "Subpixel levels (16: SGBM's, 32: refined)")
      ->capture_default_str();
  c.add_flag("!--no-lr-check", m.left_right_check, "Skip the left-right consistency check");
  c.add_flag("!--opencv-sgbm", m.own_sgm,
             "Match the left view with OpenCV's 3-way SGBM instead of our SGM");
  c.add_option("--lr-downscale", m.left_right_downscale,
               "Right view matched at 1/N resolution for the check (1: full, 2x the work)")
      ->capture_default_str();
  c.add_option("--lr-max-diff", m.left_right_max_diff_px, "Left-right check tolerance [px]")
      ->capture_default_str();
}

}  // namespace

void add_depth_command(CLI::App& root, Action& action) {
  CLI::App* depth =
      root.add_subcommand("depth", "Stereo depth and depth-map filtering (TUM layout out)");
  depth->require_subcommand(1);

  auto stereo = std::make_shared<StereoOptions>();
  CLI::App* s = depth->add_subcommand(
      "stereo", "Depth from a stereo recording: rectify, match (SGBM), filter");
  s->add_option("--left", stereo->left, "Folder of left images (sorted by name)")->required();
  s->add_option("--right", stereo->right, "Folder of right images, as many as left")->required();
  s->add_option("--rig", stereo->rig,
                "Rig configuration with a 'stereo' pair (minemap calib stereo)")
      ->required();
  s->add_option("--out", stereo->out,
                "Output TUM folder (rgb/, depth/, rgb.txt, depth.txt, camera.yaml)")
      ->required();
  s->add_option("--fps", stereo->fps,
                "Frame rate: image i is at i / fps unless the names are time stamps in "
                "seconds (\"1305031102.175304.png\") or --times is given")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  s->add_option("--times", stereo->times,
                "Time list: one time stamp [s] first on each line, one per left image in name "
                "order");
  add_matcher_options(*s, stereo->config.matcher);
  add_filter_options(*s, stereo->filters, "");
  s->callback([stereo, s, &action] {
    check_filter_flags(*s, stereo->filters);
    action = [stereo] { run_stereo(*stereo); };
  });

  auto filter = std::make_shared<FilterCommandOptions>();
  CLI::App* f =
      depth->add_subcommand("filter", "Apply a filter chain to the depth images of a TUM folder");
  f->add_option("--dataset", filter->dataset, "TUM RGB-D folder (depth.txt, depth/)")->required();
  f->add_option("--out", filter->out, "Output TUM folder")->required();
  f->add_option("--camera", filter->rig,
                "Camera/rig file or named camera for the depth scale (default: the recording's "
                "camera.yaml, else 5000 per metre)");
  add_filter_options(*f, filter->filters, "default");
  f->callback([filter, f, &action] {
    check_filter_flags(*f, filter->filters);
    if (parse_chain(filter->filters).empty()) {
      throw CLI::ValidationError("--filters", "no stage given");
    }
    action = [filter] { run_filter(*filter); };
  });
}

}  // namespace minemap::app
