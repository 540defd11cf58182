#include "minemap/ros1/bag_writer.hpp"

#include <rosbag/bag.h>

#include <sstream>

#include "minemap/core/error.hpp"
#include "minemap/io/atomic_file.hpp"
#include "minemap/io/image_io.hpp"
#include "minemap/io/staged_folder.hpp"
#include "minemap/ros1/image_messages.hpp"

namespace minemap::ros1 {

namespace fs = std::filesystem;

namespace {

std::size_t frame_count(std::size_t size, std::size_t max_frames) {
  return max_frames > 0 ? std::min(size, max_frames) : size;
}

void write_frames(rosbag::Bag& bag, const io::RgbdRecording& recording,
                  const sensor_msgs::CameraInfo& info_template, const BagWriteConfig& config,
                  std::size_t frames) {
  for (std::size_t i = 0; i < frames; ++i) {
    const io::RgbdFrame frame = recording.load(i);
    sensor_msgs::Image rgb = rgb8_message(frame.rgb);
    rgb.header.stamp = ros_time(frame.timestamp_s);
    rgb.header.frame_id = config.rgb_frame_id;
    rgb.header.seq = static_cast<std::uint32_t>(i);
    sensor_msgs::Image depth = depth_message(frame.depth_m, config.depth_millimetres);
    depth.header.stamp = ros_time(frame.depth_timestamp_s);
    depth.header.frame_id = config.depth_frame_id;
    depth.header.seq = static_cast<std::uint32_t>(i);
    sensor_msgs::CameraInfo info = info_template;
    info.header = rgb.header;
    // In time order, as a recorder writes them.
    if (depth.header.stamp < rgb.header.stamp) {
      bag.write(config.topics.depth, depth.header.stamp, depth);
      bag.write(config.topics.rgb, rgb.header.stamp, rgb);
    } else {
      bag.write(config.topics.rgb, rgb.header.stamp, rgb);
      bag.write(config.topics.depth, depth.header.stamp, depth);
    }
    bag.write(config.topics.camera_info, info.header.stamp, info);
  }
}

}  // namespace

std::size_t write_rgbd_bag(const io::RgbdRecording& recording, const PinholeCamera& camera,
                           const fs::path& bag_file, const BagWriteConfig& config) {
  const std::size_t frames = frame_count(recording.size(), config.max_frames);
  const sensor_msgs::CameraInfo info = info_from_camera(camera);
  io::write_file_atomically(bag_file, [&](const fs::path& temporary) {
    rosbag::Bag bag;
    try {
      bag.open(temporary.string(), rosbag::bagmode::Write);
      write_frames(bag, recording, info, config, frames);
      bag.close();
    } catch (const rosbag::BagException& e) {
      throw InputError(at_file(bag_file, std::string("cannot write the bag: ") + e.what()));
    }
  });
  return frames;
}

std::size_t write_tum_folder(const BagRecording& recording, const io::RigConfig& rig,
                             const fs::path& out, std::size_t max_frames) {
  const std::size_t frames = frame_count(recording.size(), max_frames);
  io::StagedFolder staged(out);
  const fs::path& folder = staged.path();
  io::ensure_directory(folder / "rgb");
  io::ensure_directory(folder / "depth");
  std::ostringstream rgb_list, depth_list;
  const std::string header = "# file: '" + recording.source().filename().string() + "'\n";
  rgb_list << "# color images\n" << header << "# timestamp filename\n";
  depth_list << "# depth maps\n" << header << "# timestamp filename\n";
  for (std::size_t i = 0; i < frames; ++i) {
    const io::RgbdFrame frame = recording.load(i);
    const std::string rgb_stamp = stamp_text(ros_time(frame.timestamp_s));
    const std::string depth_stamp = stamp_text(ros_time(frame.depth_timestamp_s));
    io::write_image(folder / "rgb" / (rgb_stamp + ".png"), frame.rgb);
    io::write_image(folder / "depth" / (depth_stamp + ".png"),
                    io::depth_to_u16(frame.depth_m, rig.depth_scale));
    rgb_list << rgb_stamp << " rgb/" << rgb_stamp << ".png\n";
    depth_list << depth_stamp << " depth/" << depth_stamp << ".png\n";
  }
  io::write_text_atomically(folder / "rgb.txt", rgb_list.str());
  io::write_text_atomically(folder / "depth.txt", depth_list.str());
  io::write_rig_config(folder / "camera.yaml", rig);
  staged.commit();
  return frames;
}

}  // namespace minemap::ros1
