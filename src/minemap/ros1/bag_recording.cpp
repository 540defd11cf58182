#include "minemap/ros1/bag_recording.hpp"

#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <mutex>
#include <set>

#include "minemap/core/error.hpp"
#include "minemap/io/tum_dataset.hpp"
#include "minemap/ros1/image_messages.hpp"

namespace minemap::ros1 {

namespace fs = std::filesystem;

struct BagRecording::Index {
  rosbag::Bag bag;
  struct Frame {
    rosbag::MessageInstance rgb, depth;
    double rgb_s, depth_s;
  };
  std::vector<Frame> frames;
  std::string depth_encoding;
  mutable std::mutex reading;  // a Bag is not safe to read from two threads
};

namespace {

std::string where(const fs::path& bag, const std::string& topic) {
  return bag.string() + ": " + topic;
}

// A bag's topics, for the message that names a missing one.
std::string topic_list(const rosbag::Bag& bag) {
  rosbag::View all(bag);
  std::set<std::string> topics;
  for (const rosbag::ConnectionInfo* c : all.getConnections()) {
    topics.insert(c->topic + " (" + c->datatype + ")");
  }
  std::string list;
  for (const std::string& t : topics) list += (list.empty() ? "" : ", ") + t;
  return list.empty() ? "none" : list;
}

// The topic's connections exist and are all of the given type.
void check_topic(const rosbag::Bag& bag, const fs::path& file, const std::string& topic,
                 const std::string& datatype) {
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  if (view.getConnections().empty()) {
    throw InputError(where(file, topic) + ": no such topic in the bag (it has " + topic_list(bag) +
                     ")");
  }
  for (const rosbag::ConnectionInfo* c : view.getConnections()) {
    if (c->datatype != datatype) {
      throw InputError(where(file, topic) + ": is " + c->datatype + ", not " + datatype);
    }
  }
}

template <class Message>
boost::shared_ptr<Message> read(const rosbag::MessageInstance& m, const std::string& at) {
  try {
    boost::shared_ptr<Message> message = m.instantiate<Message>();
    if (!message) throw InputError(at + ": a message of type " + m.getDataType());
    return message;
  } catch (const rosbag::BagException& e) {
    throw InputError(at + ": cannot read a message (" + e.what() + "): truncated or corrupt bag");
  }
}

struct StampedMessage {
  io::TumListEntry entry;  // stamp; the relative path is unused
  rosbag::MessageInstance message;
};

// Every image of a topic with its header stamp, in stamp order; checks the encodings.
std::vector<StampedMessage> stamped_images(const rosbag::Bag& bag, const fs::path& file,
                                           const std::string& topic, bool depth,
                                           std::string& encoding) {
  check_topic(bag, file, topic, "sensor_msgs/Image");
  std::vector<StampedMessage> images;
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  for (const rosbag::MessageInstance& m : view) {
    const auto image = read<sensor_msgs::Image>(m, where(file, topic));
    const std::string at = where(file, topic) + " at " + stamp_text(image->header.stamp);
    if (depth) {
      if (image->encoding != "16UC1" && image->encoding != "32FC1") {
        throw InputError(at + ": depth encoding '" + image->encoding + "' is not one of " +
                         kDepthEncodings);
      }
    } else if (image->encoding != "rgb8" && image->encoding != "bgr8" &&
               image->encoding != "mono8") {
      throw InputError(at + ": colour encoding '" + image->encoding + "' is not one of " +
                       kColorEncodings);
    }
    if (!encoding.empty() && image->encoding != encoding) {
      throw InputError(at + ": encoding '" + image->encoding + "' after '" + encoding + "'");
    }
    encoding = image->encoding;
    images.push_back({{seconds(image->header.stamp), {}}, m});
  }
  // In stamp order (a bag is in receipt order); message handles cannot be assigned, so the
  // order is built by index.
  std::vector<std::size_t> order(images.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return images[a].entry.timestamp_s < images[b].entry.timestamp_s;
  });
  std::vector<StampedMessage> sorted;
  sorted.reserve(images.size());
  for (std::size_t i : order) sorted.push_back(images[i]);
  return sorted;
}

std::vector<io::TumListEntry> entries(const std::vector<StampedMessage>& images) {
  std::vector<io::TumListEntry> out;
  for (const StampedMessage& s : images) out.push_back(s.entry);
  return out;
}

void open_bag(rosbag::Bag& bag, const fs::path& file) {
  if (!fs::is_regular_file(file)) throw InputError(at_file(file, "bag not found"));
  try {
    bag.open(file.string(), rosbag::bagmode::Read);
  } catch (const rosbag::BagUnindexedException&) {
    throw InputError(at_file(file,
                             "unindexed bag (recording cut short?): `rosbag reindex` "
                             "rebuilds its index"));
  } catch (const rosbag::BagException& e) {
    throw InputError(at_file(
        file, std::string("cannot read the bag, truncated or not a bag (") + e.what() + ")"));
  }
}

}  // namespace

BagRecording::BagRecording(fs::path bag, BagRecordingConfig config)
    : bag_(std::move(bag)), config_(std::move(config)), index_(std::make_unique<Index>()) {}

BagRecording::~BagRecording() = default;

std::unique_ptr<BagRecording> BagRecording::open(const fs::path& bag, BagRecordingConfig config) {
  std::unique_ptr<BagRecording> recording(new BagRecording(bag, std::move(config)));
  Index& index = *recording->index_;
  const BagTopics& topics = recording->config_.topics;
  open_bag(index.bag, bag);
  std::string rgb_encoding;
  const std::vector<StampedMessage> rgb =
      stamped_images(index.bag, bag, topics.rgb, false, rgb_encoding);
  const std::vector<StampedMessage> depth =
      stamped_images(index.bag, bag, topics.depth, true, index.depth_encoding);
  for (const io::Association& a :
       io::associate(entries(rgb), entries(depth), recording->config_.max_difference_s)) {
    index.frames.push_back({rgb[a.rgb_index].message, depth[a.depth_index].message,
                            rgb[a.rgb_index].entry.timestamp_s,
                            depth[a.depth_index].entry.timestamp_s});
  }
  if (index.frames.empty()) {
    throw InputError(at_file(bag, "no images of " + topics.rgb + " (" + std::to_string(rgb.size()) +
                                      ") and " + topics.depth + " (" +
                                      std::to_string(depth.size()) + ") associate within " +
                                      std::to_string(recording->config_.max_difference_s) + " s"));
  }
  return recording;
}

std::size_t BagRecording::size() const { return index_->frames.size(); }

double BagRecording::timestamp(std::size_t index) const { return index_->frames.at(index).rgb_s; }

std::string BagRecording::frame_origin(std::size_t index) const {
  return where(bag_, config_.topics.rgb) + " at " +
         stamp_text(ros_time(index_->frames.at(index).rgb_s));
}

const std::string& BagRecording::depth_encoding() const { return index_->depth_encoding; }

io::RgbdFrame BagRecording::load(std::size_t index) const {
  const Index::Frame& f = index_->frames.at(index);
  boost::shared_ptr<sensor_msgs::Image> rgb, depth;
  {
    std::lock_guard lock(index_->reading);
    rgb = read<sensor_msgs::Image>(f.rgb, frame_origin(index));
    depth = read<sensor_msgs::Image>(f.depth, where(bag_, config_.topics.depth));
  }
  io::RgbdFrame frame;
  frame.timestamp_s = f.rgb_s;
  frame.depth_timestamp_s = f.depth_s;
  frame.rgb = color_from_message(*rgb, frame_origin(index));
  const std::string depth_at =
      where(bag_, config_.topics.depth) + " at " + stamp_text(depth->header.stamp);
  frame.depth_m = depth_from_message(*depth, depth_at);
  if (frame.rgb.size() != frame.depth_m.size()) {
    throw InputError(depth_at + ": depth image is " + std::to_string(frame.depth_m.cols) + "x" +
                     std::to_string(frame.depth_m.rows) + " but its colour image is " +
                     std::to_string(frame.rgb.cols) + "x" + std::to_string(frame.rgb.rows));
  }
  return frame;
}

io::RigConfig BagRecording::camera() const {
  const std::string& topic = config_.topics.camera_info;
  std::lock_guard lock(index_->reading);
  check_topic(index_->bag, bag_, topic, "sensor_msgs/CameraInfo");
  rosbag::View view(index_->bag, rosbag::TopicQuery(topic));
  const auto info = read<sensor_msgs::CameraInfo>(*view.begin(), where(bag_, topic));
  io::RigConfig rig;
  rig.depth_camera = camera_from_info(*info, where(bag_, topic));
  rig.depth_scale = index_->depth_encoding == "16UC1" ? 1000.0 : 5000.0;
  return rig;
}

}  // namespace minemap::ros1
