// minemap_ros with real ROS processes: a roscore of its own (free port, private ROS_HOME and
// ROS_LOG_DIR), the node, and this test as the player of a bag made from TUM fr1 frames (on
// rosbag_storage and roscpp) and as the listener of what the node publishes. Poses must arrive
// for >= 95 % of the frames, and the published trajectory's APE must be within 10 % of the
// offline run's (`minemap run --bag` on the same bag). Prints the node's frames/s and the
// latency from image to pose.

#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/GetPlan.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Trigger.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "minemap/ros1/bag_recording.hpp"
#include "minemap/ros1/image_messages.hpp"
#include "ros1/ros_processes.hpp"
#include "support/cli.hpp"
#include "support/test_data.hpp"

namespace minemap {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kFrames = 200;
// Played at this share of the recorded rate (30 Hz): 0.25 keeps up on 2 cores shared with a
// sanitizer build; MINEMAP_ROS_TEST_RATE sets another for measurements (docs/ros.md).
double play_rate() {
  const char* rate = std::getenv("MINEMAP_ROS_TEST_RATE");
  return rate ? std::atof(rate) : 0.25;
}
// SLAM single-threaded in the node and offline, so that both see the same frames processed the
// same way (threaded mapping is not deterministic: its APE on these frames varies by +-8 % from
// run to run, docs/ros.md); MINEMAP_ROS_TEST_THREADED=1 runs both threaded instead.
bool threaded() {
  const char* threaded = std::getenv("MINEMAP_ROS_TEST_THREADED");
  return threaded && std::string(threaded) == "1";
}

// What the node publishes, as it arrives.
struct Listener {
  std::mutex mutex;
  std::map<std::uint64_t, Clock::time_point> pose_at;  // by stamp (ns)
  nav_msgs::Path path;
  std::size_t paths = 0, clouds = 0, grids = 0, cloud_points = 0;

  void on_pose(const geometry_msgs::PoseStamped& p) {
    std::lock_guard lock(mutex);
    pose_at.emplace(p.header.stamp.toNSec(), Clock::now());
  }
  void on_path(const nav_msgs::Path& p) {
    std::lock_guard lock(mutex);
    path = p;
    ++paths;
  }
  void on_cloud(const sensor_msgs::PointCloud2& c) {
    std::lock_guard lock(mutex);
    ++clouds;
    cloud_points = c.width;
  }
  void on_grid(const nav_msgs::OccupancyGrid&) {
    std::lock_guard lock(mutex);
    ++grids;
  }
};

void write_tum(const fs::path& file, const nav_msgs::Path& path) {
  std::ofstream out(file);
  out.precision(17);
  for (const geometry_msgs::PoseStamped& p : path.poses) {
    out << ros1::stamp_text(p.header.stamp) << ' ' << p.pose.position.x << ' ' << p.pose.position.y
        << ' ' << p.pose.position.z << ' ' << p.pose.orientation.x << ' ' << p.pose.orientation.y
        << ' ' << p.pose.orientation.z << ' ' << p.pose.orientation.w << '\n';
  }
}

double ape_rmse(const fs::path& groundtruth, const fs::path& estimate) {
  const test::CliResult r = test::run_cli("-q eval ape " + groundtruth.string() + " " +
                                          estimate.string() + " --align se3 --json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return nlohmann::json::parse(r.output.substr(r.output.find('{'))).at("rmse").get<double>();
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

template <class Predicate>
bool wait_for(Predicate done, std::chrono::seconds limit) {
  const auto until = Clock::now() + limit;
  while (!done()) {
    if (Clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return true;
}

struct Player {
  ros::Publisher rgb, depth, info;
};

// Every message of the bag at its recorded time, scaled by the rate; returns when each colour
// image was sent, by stamp (ns).
std::map<std::uint64_t, Clock::time_point> play(const fs::path& bag_file, Player& player) {
  const ros1::BagTopics topics;
  std::map<std::uint64_t, Clock::time_point> sent_at;
  rosbag::Bag bag(bag_file.string());
  rosbag::View view(bag);
  const ros::Time first = view.getBeginTime();
  const double rate = play_rate();
  const auto start = Clock::now();
  for (const rosbag::MessageInstance& m : view) {
    std::this_thread::sleep_until(
        start + std::chrono::duration_cast<Clock::duration>(
                    std::chrono::duration<double>((m.getTime() - first).toSec() / rate)));
    if (m.getTopic() == topics.camera_info) {
      player.info.publish(*m.instantiate<sensor_msgs::CameraInfo>());
    } else if (m.getTopic() == topics.depth) {
      player.depth.publish(*m.instantiate<sensor_msgs::Image>());
    } else {
      const auto image = m.instantiate<sensor_msgs::Image>();
      sent_at.emplace(image->header.stamp.toNSec(), Clock::now());
      player.rgb.publish(*image);
    }
  }
  return sent_at;
}

// Until every frame has its pose or none came for 5 s (the node has caught up).
void wait_for_poses(Listener& listener, std::size_t frames) {
  std::size_t seen = 0;
  auto last_change = Clock::now();
  wait_for(
      [&] {
        std::lock_guard lock(listener.mutex);
        if (listener.pose_at.size() != seen) {
          seen = listener.pose_at.size();
          last_change = Clock::now();
        }
        return seen >= frames || Clock::now() - last_change > std::chrono::seconds(5);
      },
      std::chrono::seconds(120));
}

// Prints the figures (docs/ros.md) and returns the share of frames with a pose.
double report(const Listener& listener, const std::map<std::uint64_t, Clock::time_point>& sent_at,
              Clock::time_point played) {
  std::vector<double> latency_ms;
  Clock::time_point last_pose = sent_at.begin()->second;
  for (const auto& [stamp, at] : listener.pose_at) {
    last_pose = std::max(last_pose, at);
    if (const auto sent = sent_at.find(stamp); sent != sent_at.end()) {
      latency_ms.push_back(std::chrono::duration<double, std::milli>(at - sent->second).count());
    }
  }
  const double share = static_cast<double>(latency_ms.size()) / static_cast<double>(sent_at.size());
  const double seconds = std::chrono::duration<double>(last_pose - sent_at.begin()->second).count();
  std::printf(
      "minemap_ros: %zu frames played at %.2fx (%.1f s), poses for %zu (%.1f %%), %.1f frames/s "
      "end to end; latency image -> pose median %.1f ms, p95 %.1f ms, max %.1f ms; %zu paths, "
      "%zu clouds (%zu voxels), %zu floor grids; caught up %.1f s after the last frame\n",
      sent_at.size(), play_rate(),
      std::chrono::duration<double>(played - sent_at.begin()->second).count(), latency_ms.size(),
      100.0 * share, static_cast<double>(latency_ms.size()) / seconds, percentile(latency_ms, 0.5),
      percentile(latency_ms, 0.95), percentile(latency_ms, 1.0), listener.paths, listener.clouds,
      listener.cloud_points, listener.grids,
      std::chrono::duration<double>(last_pose - played).count());
  return share;
}

TEST(MinemapRosNode, TracksABagPlayedThroughARealRoscore) {
  MINEMAP_REQUIRE_DATA(data, "tum_rgbd_freiburg1_rpy");
  const fs::path dir = test::scratch_dir();
  const fs::path bag_file = dir / "fr1.bag";
  test::CliResult r =
      test::run_cli("-q dataset to-bag --dataset " + data.string() + " --camera tum-fr1 --out " +
                    bag_file.string() + " --max-frames " + std::to_string(kFrames));
  ASSERT_EQ(r.exit_code, 0) << r.output;

  const int port = test::free_port();
  test::use_private_master(port, dir);
  test::ChildProcess roscore({"roscore", "-p", std::to_string(port)}, dir / "roscore.log");
  ros::M_string remappings;
  ros::init(remappings, "minemap_test_player", ros::init_options::NoSigintHandler);
  ASSERT_TRUE(wait_for([] { return ros::master::check(); }, std::chrono::seconds(30)))
      << "roscore did not start (" << (dir / "roscore.log") << ")";
  test::ChildProcess node({MINEMAP_ROS_NODE_PATH, "__name:=minemap", "_camera:=tum-fr1",
                           std::string("_single_threaded:=") + (threaded() ? "false" : "true"),
                           "_vehicle:=config/vehicles/inspection-robot.yaml",
                           "_save_folder:=" + (dir / "maps").string(), "_floor_period:=2.0"},
                          dir / "node.log");

  ros::NodeHandle nh;
  Listener listener;
  ros::Subscriber poses = nh.subscribe("/minemap/pose", 500, &Listener::on_pose, &listener);
  ros::Subscriber path = nh.subscribe("/minemap/path", 5, &Listener::on_path, &listener);
  ros::Subscriber cloud = nh.subscribe("/minemap/occupied", 5, &Listener::on_cloud, &listener);
  ros::Subscriber grid = nh.subscribe("/minemap/feasible_floor", 5, &Listener::on_grid, &listener);
  const ros1::BagTopics topics;
  Player player{nh.advertise<sensor_msgs::Image>(topics.rgb, 30),
                nh.advertise<sensor_msgs::Image>(topics.depth, 30),
                nh.advertise<sensor_msgs::CameraInfo>(topics.camera_info, 30)};
  ros::AsyncSpinner spinner(2);
  spinner.start();
  ASSERT_TRUE(wait_for(
      [&] {
        return player.rgb.getNumSubscribers() > 0 && player.depth.getNumSubscribers() > 0 &&
               poses.getNumPublishers() > 0;
      },
      std::chrono::seconds(30)))
      << "the node did not subscribe (" << (dir / "node.log") << ")";

  const std::map<std::uint64_t, Clock::time_point> sent_at = play(bag_file, player);
  const auto played = Clock::now();
  wait_for_poses(listener, sent_at.size());
  ros::ServiceClient save = nh.serviceClient<std_srvs::Trigger>("/minemap/save_map");
  std_srvs::Trigger trigger;
  EXPECT_TRUE(save.call(trigger) && trigger.response.success) << trigger.response.message;
  EXPECT_TRUE(fs::exists(dir / "maps" / "map.bt"));
  // ~plan answers over the live map: from the first pose to the last. fr1_rpy is a desk seen
  // from a hand, no floor a vehicle drives on, so "no path" (an empty plan, the reason in the
  // node's log) is the expected answer; a plan, if any, must start and end at the poses asked.
  ros::ServiceClient planner = nh.serviceClient<nav_msgs::GetPlan>("/minemap/plan");
  nav_msgs::GetPlan get_plan;
  {
    std::lock_guard lock(listener.mutex);
    ASSERT_FALSE(listener.pose_at.empty());
  }
  get_plan.request.start.pose.orientation.w = 1.0;
  get_plan.request.goal.pose.position.x = 0.5;
  get_plan.request.goal.pose.orientation.w = 1.0;
  ASSERT_TRUE(planner.call(get_plan)) << "the plan service did not answer";
  if (!get_plan.response.plan.poses.empty()) {
    const auto& first = get_plan.response.plan.poses.front().pose.position;
    const auto& last = get_plan.response.plan.poses.back().pose.position;
    EXPECT_LT(std::hypot(first.x, first.y), 0.2);
    EXPECT_LT(std::hypot(last.x - 0.5, last.y), 0.3);
  }

  // The node finishes: the final trajectory (after its last bundle adjustment) is published.
  const std::size_t paths_before = listener.paths;
  EXPECT_EQ(node.stop(std::chrono::seconds(60)), 0) << (dir / "node.log");
  wait_for([&] { return listener.paths > paths_before; }, std::chrono::seconds(5));
  spinner.stop();

  std::lock_guard lock(listener.mutex);
  ASSERT_FALSE(listener.pose_at.empty()) << (dir / "node.log");
  EXPECT_GE(report(listener, sent_at, played), 0.95);
  EXPECT_GT(listener.clouds, 0u);
  EXPECT_GT(listener.grids, 0u);
  ASSERT_GE(listener.path.poses.size(), sent_at.size() * 95 / 100);

  // The offline run of the same pipeline on the same bag.
  write_tum(dir / "live.txt", listener.path);
  r = test::run_cli("-q run --bag " + bag_file.string() + " --camera tum-fr1 --no-report" +
                    (threaded() ? "" : " --single-threaded") + " --out " +
                    (dir / "offline").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path groundtruth = data / "groundtruth.txt";
  const double live = ape_rmse(groundtruth, dir / "live.txt");
  const double offline = ape_rmse(groundtruth, dir / "offline" / "trajectory.txt");
  std::printf("minemap_ros: APE (SE(3)) live %.4f m, offline %.4f m\n", live, offline);
  EXPECT_LE(std::abs(live - offline), 0.10 * offline);
}

}  // namespace
}  // namespace minemap
