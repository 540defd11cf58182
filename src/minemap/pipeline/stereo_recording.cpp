#include "minemap/pipeline/stereo_recording.hpp"

#include <fmt/format.h>

#include <chrono>
#include <sstream>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/image_io.hpp"
#include "minemap/io/image_sequence.hpp"
#include "minemap/io/staged_folder.hpp"

namespace minemap::pipeline {

namespace fs = std::filesystem;

StereoRecordingResult stereo_to_rgbd(const StereoRecordingConfig& c) {
  if (!c.rig.stereo) throw InputError("rig: key 'stereo' is missing: no stereo pair to rectify");
  const io::ImageSequence left_sequence = io::read_image_sequence(c.left, c.fps, c.times);
  const std::vector<fs::path>& left = left_sequence.images;
  const std::vector<fs::path> right = io::read_image_sequence(c.right, c.fps).images;
  if (left.size() != right.size()) {
    throw InputError(c.right.string() + ": " + std::to_string(right.size()) + " images, but " +
                     c.left.string() + " has " + std::to_string(left.size()));
  }
  StereoRecordingResult result;
  result.frames = left.size();
  result.timed_by = !c.times.empty() ? c.times.string()
                    : left_sequence.timed_by_names
                        ? std::string("the file names")
                        : fmt::format("frame numbers at {} frames/s", c.fps);
  depth::DepthStreamConfig stream_config;
  stream_config.stereo = c.stereo;
  stream_config.filters = c.filters;
  depth::DepthStream stream(*c.rig.stereo, stream_config);  // two frames in flight, in order
  io::StagedFolder staged(c.out);  // moved into place once every frame is written
  const fs::path& out = staged.path();
  io::ensure_directory(out / "rgb");
  io::ensure_directory(out / "depth");
  std::ostringstream rgb_list, depth_list;
  rgb_list << "# rectified left images\n# timestamp filename\n";
  depth_list << "# depth from stereo, " << c.rig.depth_scale
             << " units per metre\n# timestamp filename\n";
  const auto start = std::chrono::steady_clock::now();
  double valid = 0.0;
  std::size_t next = 0;
  const auto source = [&]() -> std::optional<depth::StereoInput> {
    if (next == left.size()) return std::nullopt;
    const std::size_t i = next++;
    return depth::StereoInput{io::read_color_image(left[i]), io::read_color_image(right[i])};
  };
  const auto sink = [&](depth::DepthStreamResult r) {  // in frame order
    const cv::Mat& depth_m = r.filtered_m;
    valid += cv::countNonZero(depth_m) / static_cast<double>(depth_m.total());
    const double t = left_sequence.timestamps_s[r.index];
    const std::string name = fmt::format("{:.6f}.png", t);
    io::write_image(out / "rgb" / name, r.stereo.left_rectified);
    io::write_image(out / "depth" / name, io::depth_to_u16(depth_m, c.rig.depth_scale));
    rgb_list << fmt::format("{:.6f}", t) << " rgb/" << name << "\n";
    depth_list << fmt::format("{:.6f}", t) << " depth/" << name << "\n";
  };
  stream.run(source, sink);
  io::write_text_atomically(out / "rgb.txt", rgb_list.str());
  io::write_text_atomically(out / "depth.txt", depth_list.str());
  // The depth (and the RGB written beside it) is in the rectified left camera.
  io::RigConfig depth_rig;
  depth_rig.depth_camera = stream.depth_camera();
  depth_rig.depth_scale = c.rig.depth_scale;
  io::write_rig_config(out / "camera.yaml", depth_rig);
  staged.commit();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.valid_fraction = result.frames ? valid / static_cast<double>(result.frames) : 0.0;
  result.baseline_m = stream.baseline_m();
  result.depth_camera = stream.depth_camera();
  return result;
}

}  // namespace minemap::pipeline
