// minemap_ros: the pipeline of `minemap run` as a ROS 1 node. Subscribes to colour, depth and
// (without ~camera) camera info, time-synchronized; publishes the camera pose, tf map -> camera,
// the trajectory, the occupied voxels, the vehicle's feasible floor and the tracking state;
// ~save_map writes the maps; ~plan (nav_msgs/GetPlan) plans a path for the vehicle. Thin: the run
// itself is pipeline::LiveRun (docs/ros.md). C++17: ROS 1's message headers do not compile as
// C++20.

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <nav_msgs/GetPlan.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <spdlog/spdlog.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/transform_broadcaster.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstring>
#include <mutex>

#include "live_setup.hpp"
#include "minemap/core/error.hpp"
#include "minemap/ros1/image_messages.hpp"

namespace minemap::ros_node {

namespace {

using sensor_msgs::CameraInfo;
using sensor_msgs::Image;
using ImagePair = message_filters::sync_policies::ApproximateTime<Image, Image>;
using ImageTriple = message_filters::sync_policies::ApproximateTime<Image, Image, CameraInfo>;

NodeParameters read_parameters(const ros::NodeHandle& pnh) {
  NodeParameters p;
  pnh.param("rgb_topic", p.rgb_topic, p.rgb_topic);
  pnh.param("depth_topic", p.depth_topic, p.depth_topic);
  pnh.param("camera_info_topic", p.camera_info_topic, p.camera_info_topic);
  pnh.param("camera", p.camera, p.camera);
  pnh.param("max_difference", p.max_difference_s, p.max_difference_s);
  pnh.param("map_frame", p.map_frame, p.map_frame);
  pnh.param("camera_frame", p.camera_frame, p.camera_frame);
  pnh.param("vehicle", p.vehicle, p.vehicle);
  pnh.param("resolution", p.resolution_m, p.resolution_m);
  pnh.param("occupancy_every", p.occupancy_every, p.occupancy_every);
  pnh.param("filters", p.filters, p.filters);
  pnh.param("single_threaded", p.single_threaded, p.single_threaded);
  pnh.param("loop_closing", p.loop_closing, p.loop_closing);
  pnh.param("queue", p.queue, p.queue);
  pnh.param("map_period", p.map_period_s, p.map_period_s);
  pnh.param("floor_period", p.floor_period_s, p.floor_period_s);
  pnh.param("save_folder", p.save_folder, p.save_folder);
  pnh.param("save_on_exit", p.save_on_exit, p.save_on_exit);
  return p;
}

geometry_msgs::Pose pose_message(const Rigid3d& world_from_camera) {
  geometry_msgs::Pose pose;
  const Eigen::Vector3d t = world_from_camera.translation();
  const Eigen::Quaterniond q = world_from_camera.rotation();
  pose.position.x = t.x();
  pose.position.y = t.y();
  pose.position.z = t.z();
  pose.orientation.x = q.x();
  pose.orientation.y = q.y();
  pose.orientation.z = q.z();
  pose.orientation.w = q.w();
  return pose;
}

sensor_msgs::PointCloud2 cloud_message(const pipeline::OccupiedVoxels& voxels,
                                       const std::string& frame) {
  sensor_msgs::PointCloud2 cloud;
  cloud.header.stamp = ros::Time::now();
  cloud.header.frame_id = frame;
  cloud.height = 1;
  cloud.width = static_cast<std::uint32_t>(voxels.centres_world.size());
  const char* names[] = {"x", "y", "z"};
  for (std::uint32_t i = 0; i < 3; ++i) {
    sensor_msgs::PointField field;
    field.name = names[i];
    field.offset = 4 * i;
    field.datatype = sensor_msgs::PointField::FLOAT32;
    field.count = 1;
    cloud.fields.push_back(field);
  }
  cloud.is_bigendian = false;
  cloud.point_step = 12;
  cloud.row_step = 12 * cloud.width;
  cloud.is_dense = true;
  cloud.data.resize(cloud.row_step);
  for (std::size_t i = 0; i < voxels.centres_world.size(); ++i) {
    std::memcpy(&cloud.data[12 * i], voxels.centres_world[i].data(), 12);
  }
  return cloud;
}

nav_msgs::OccupancyGrid grid_message(const pipeline::FeasibleFloor& floor,
                                     const std::string& frame) {
  nav_msgs::OccupancyGrid grid;
  grid.header.stamp = ros::Time::now();
  grid.header.frame_id = frame;
  grid.info.map_load_time = grid.header.stamp;
  grid.info.resolution = static_cast<float>(floor.resolution_m);
  grid.info.width = static_cast<std::uint32_t>(floor.width);
  grid.info.height = static_cast<std::uint32_t>(floor.height);
  grid.info.origin.position.x = floor.origin_x_m;
  grid.info.origin.position.y = floor.origin_y_m;
  grid.info.origin.position.z = floor.floor_z_m;
  grid.info.origin.orientation.w = 1.0;
  grid.data = floor.cells;
  return grid;
}

class Node {
 public:
  Node(ros::NodeHandle nh, ros::NodeHandle pnh)
      : nh_(nh),
        pnh_(pnh),
        p_(read_parameters(pnh)),
        rgb_(nh, p_.rgb_topic, 5),
        depth_(nh, p_.depth_topic, 5) {
    pose_ = pnh_.advertise<geometry_msgs::PoseStamped>("pose", 30);
    path_ = pnh_.advertise<nav_msgs::Path>("path", 1, true);
    occupied_ = pnh_.advertise<sensor_msgs::PointCloud2>("occupied", 1, true);
    floor_ = pnh_.advertise<nav_msgs::OccupancyGrid>("feasible_floor", 1, true);
    state_ = pnh_.advertise<std_msgs::String>("tracking_state", 30);
    save_ = pnh_.advertiseService("save_map", &Node::on_save, this);
    plan_ = pnh_.advertiseService("plan", &Node::on_plan, this);
    const ros::Duration max_interval(p_.max_difference_s);
    if (p_.camera.empty()) {
      info_ =
          std::make_unique<message_filters::Subscriber<CameraInfo>>(nh, p_.camera_info_topic, 5);
      triple_ = std::make_unique<message_filters::Synchronizer<ImageTriple>>(ImageTriple(10), rgb_,
                                                                             depth_, *info_);
      triple_->setMaxIntervalDuration(max_interval);
      triple_->registerCallback(&Node::on_triple, this);
    } else {
      pair_ =
          std::make_unique<message_filters::Synchronizer<ImagePair>>(ImagePair(10), rgb_, depth_);
      pair_->setMaxIntervalDuration(max_interval);
      pair_->registerCallback(&Node::on_pair, this);
      start(std::nullopt);  // the camera is known: fail now on a bad parameter
    }
    spdlog::info(
        "minemap_ros: {} + {}{} -> {}/{{pose,path,occupied,feasible_floor,"
        "tracking_state}}, tf {} -> {}",
        p_.rgb_topic, p_.depth_topic, p_.camera.empty() ? " + " + p_.camera_info_topic : "",
        pnh_.getNamespace(), p_.map_frame, p_.camera_frame);
  }

  [[nodiscard]] bool failed() {
    std::lock_guard lock(mutex_);
    return failed_;
  }

  // The end: the frames waiting are processed, the final maps published and (save_on_exit)
  // written.
  void finish() {
    std::unique_ptr<pipeline::LiveRun> run;
    std::size_t pushed = 0;
    {
      std::lock_guard lock(mutex_);
      run = std::move(run_);  // no frame is pushed after this
      pushed = pushed_;
    }
    if (!run) return;
    run->finish();
    if (!p_.save_on_exit) return;
    if (pushed == 0) {
      spdlog::info("minemap_ros: no frame came: nothing to save");
      return;
    }
    for (const auto& file : run->save(p_.save_folder)) spdlog::info("saved {}", file.string());
  }

 private:
  void start(const std::optional<PinholeCamera>& camera) {
    pipeline::LiveCallbacks callbacks;
    callbacks.pose = [this](const pipeline::LivePose& pose) { publish(pose); };
    callbacks.status = [this](const pipeline::LiveStatus& status) {
      std_msgs::String state;
      state.data = status.state;
      state_.publish(state);
    };
    callbacks.trajectory = [this](const Trajectory& t) { publish(t); };
    callbacks.occupied = [this](const pipeline::OccupiedVoxels& voxels) {
      occupied_.publish(cloud_message(voxels, p_.map_frame));
    };
    callbacks.floor = [this](const pipeline::FeasibleFloor& floor) {
      spdlog::info("minemap_ros: feasible floor of '{}': {}x{} cells in {:.2f} s", floor.vehicle,
                   floor.width, floor.height, floor.seconds);
      floor_.publish(grid_message(floor, p_.map_frame));
    };
    run_ = make_live_run(p_, camera, std::move(callbacks));
  }

  void publish(const pipeline::LivePose& pose) {
    geometry_msgs::PoseStamped stamped;
    stamped.header.stamp = ros1::ros_time(pose.timestamp_s);
    stamped.header.frame_id = p_.map_frame;
    stamped.pose = pose_message(pose.world_from_camera);
    pose_.publish(stamped);
    geometry_msgs::TransformStamped tf;
    tf.header = stamped.header;
    tf.child_frame_id = p_.camera_frame;
    tf.transform.translation.x = stamped.pose.position.x;
    tf.transform.translation.y = stamped.pose.position.y;
    tf.transform.translation.z = stamped.pose.position.z;
    tf.transform.rotation = stamped.pose.orientation;
    tf_.sendTransform(tf);
  }

  void publish(const Trajectory& trajectory) {
    nav_msgs::Path path;
    path.header.stamp = ros::Time::now();
    path.header.frame_id = p_.map_frame;
    for (const StampedPose& p : trajectory) {
      geometry_msgs::PoseStamped stamped;
      stamped.header.stamp = ros1::ros_time(p.timestamp_s);
      stamped.header.frame_id = p_.map_frame;
      stamped.pose = pose_message(p.world_from_camera);
      path.poses.push_back(stamped);
    }
    path_.publish(path);
  }

  void push(const Image& rgb, const Image& depth) {
    io::RgbdFrame frame;
    try {
      frame.timestamp_s = ros1::seconds(rgb.header.stamp);
      frame.depth_timestamp_s = ros1::seconds(depth.header.stamp);
      frame.rgb = ros1::color_from_message(rgb, p_.rgb_topic);
      frame.depth_m = ros1::depth_from_message(depth, p_.depth_topic);
      if (frame.rgb.size() != frame.depth_m.size()) {
        throw InputError(p_.depth_topic + ": " + std::to_string(frame.depth_m.cols) + "x" +
                         std::to_string(frame.depth_m.rows) + " depth for " +
                         std::to_string(frame.rgb.cols) + "x" + std::to_string(frame.rgb.rows) +
                         " colour on " + p_.rgb_topic);
      }
    } catch (const InputError& e) {
      if (refused_++ == 0) spdlog::error("minemap_ros: frame refused: {}", e.what());
      return;
    }
    try {
      run_->check();
    } catch (const std::exception& e) {
      fail(e.what());
      return;
    }
    run_->push(std::move(frame));
    ++pushed_;
  }

  // The node cannot go on: one line, then the main thread ends it (exit status 1).
  void fail(const std::string& what) {
    if (stopped_) return;
    stopped_ = failed_ = true;
    spdlog::error("minemap_ros: {}", what);
    ::kill(::getpid(), SIGTERM);
  }

  void on_pair(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth) {
    std::lock_guard lock(mutex_);
    if (run_ && !stopped_) push(*rgb, *depth);
  }

  void on_triple(const sensor_msgs::ImageConstPtr& rgb, const sensor_msgs::ImageConstPtr& depth,
                 const sensor_msgs::CameraInfoConstPtr& info) {
    std::lock_guard lock(mutex_);
    if (!run_ && !stopped_) {
      try {
        start(ros1::camera_from_info(*info, p_.camera_info_topic));
      } catch (const InputError& e) {
        fail(e.what());
        return;
      }
    }
    if (run_ && !stopped_) push(*rgb, *depth);
  }

  bool on_save(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
    // Held while saving: finish() cannot take the run away meanwhile (frames wait).
    std::lock_guard lock(mutex_);
    try {
      if (!run_) throw InputError("no frame yet: nothing to save");
      std::string files;
      for (const auto& file : run_->save(p_.save_folder)) files += file.string() + " ";
      response.success = true;
      response.message = files;
    } catch (const std::exception& e) {
      response.success = false;
      response.message = e.what();
    }
    return true;
  }

  // The vehicle's path from start to goal (their x, y and yaw in the map frame) over the map as
  // it stands; an empty plan when there is none (the reason goes to the log). The call fails
  // without a vehicle or before the first frame.
  bool on_plan(nav_msgs::GetPlan::Request& request, nav_msgs::GetPlan::Response& response) {
    std::lock_guard lock(mutex_);  // as on_save: finish() waits
    const auto yaw = [](const geometry_msgs::Quaternion& q) {
      return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
    };
    try {
      if (!run_) throw InputError("no frame yet: no map to plan in");
      const geometry_msgs::Pose& a = request.start.pose;
      const geometry_msgs::Pose& b = request.goal.pose;
      const pipeline::LivePlan plan = run_->plan(a.position.x, a.position.y, yaw(a.orientation),
                                                 b.position.x, b.position.y, yaw(b.orientation));
      response.plan.header.frame_id = p_.map_frame;
      response.plan.header.stamp = ros::Time::now();
      for (const pipeline::LivePathPose& p : plan.poses) {
        geometry_msgs::PoseStamped s;
        s.header = response.plan.header;
        s.pose.position.x = p.x;
        s.pose.position.y = p.y;
        s.pose.position.z = p.z;
        s.pose.orientation.z = std::sin(0.5 * p.heading_rad);
        s.pose.orientation.w = std::cos(0.5 * p.heading_rad);
        response.plan.poses.push_back(s);
      }
      if (plan.poses.empty()) {
        spdlog::warn("minemap_ros: plan: {} ({})", plan.status, plan.reason);
      } else {
        spdlog::info("minemap_ros: plan: {:.2f} m, minimum clearance {:.2f} m, {:.2f} s",
                     plan.length_m, plan.min_clearance_m, plan.seconds);
      }
      return true;
    } catch (const std::exception& e) {
      spdlog::error("minemap_ros: plan: {}", e.what());
      return false;
    }
  }

  ros::NodeHandle nh_, pnh_;
  NodeParameters p_;
  message_filters::Subscriber<Image> rgb_, depth_;
  std::unique_ptr<message_filters::Subscriber<CameraInfo>> info_;
  std::unique_ptr<message_filters::Synchronizer<ImagePair>> pair_;
  std::unique_ptr<message_filters::Synchronizer<ImageTriple>> triple_;
  ros::Publisher pose_, path_, occupied_, floor_, state_;
  ros::ServiceServer save_, plan_;
  tf2_ros::TransformBroadcaster tf_;
  std::mutex mutex_;  // run_ and the frame callbacks
  std::unique_ptr<pipeline::LiveRun> run_;
  bool stopped_ = false, failed_ = false;  // under mutex_
  std::size_t refused_ = 0, pushed_ = 0;   // under mutex_
};

// SIGINT and SIGTERM are taken by sigwait on the main thread (blocked everywhere else), so that
// the run can finish and publish its final maps before ROS shuts down.
sigset_t stop_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

}  // namespace

int run_node(int argc, char** argv) {
  const sigset_t signals = stop_signals();
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);  // before any thread starts
  ros::init(argc, argv, "minemap", ros::init_options::NoSigintHandler);
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  ros::NodeHandle nh, pnh("~");
  std::unique_ptr<Node> node;
  try {
    node = std::make_unique<Node>(nh, pnh);
  } catch (const std::exception& e) {
    spdlog::error("minemap_ros: {}", e.what());
    return 1;
  }
  ros::AsyncSpinner spinner(2);
  spinner.start();
  int signal = 0;
  sigwait(&signals, &signal);
  spdlog::info("minemap_ros: {}: finishing the run", strsignal(signal));
  int status = node->failed() ? 1 : 0;
  try {
    node->finish();
  } catch (const std::exception& e) {
    spdlog::error("minemap_ros: {}", e.what());
    status = 1;
  }
  ros::Duration(0.5).sleep();  // the final messages go out
  spinner.stop();
  node.reset();
  ros::shutdown();
  return status;
}

}  // namespace minemap::ros_node

int main(int argc, char** argv) { return minemap::ros_node::run_node(argc, argv); }
