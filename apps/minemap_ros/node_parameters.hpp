#pragma once
// The node's parameters as read from the ROS parameter server (ros_node.cpp), before they are
// mapped onto the pipeline's config structs (live_setup.cpp). Defaults are `minemap run`'s.

#include <string>

namespace minemap::ros_node {

struct NodeParameters {
  // Topics (relative names resolve in the node's namespace; remap them in the launch file).
  std::string rgb_topic = "/camera/rgb/image_color";
  std::string depth_topic = "/camera/depth/image";
  std::string camera_info_topic = "/camera/rgb/camera_info";
  // A camera/rig file or a named camera (tum-fr1); empty: the first CameraInfo's intrinsics.
  std::string camera;
  double max_difference_s = 0.02;  // RGB-depth pairing (TUM associate.py's 0.02 s)
  // Frames.
  std::string map_frame = "map";
  std::string camera_frame = "camera";
  // The pipeline (minemap run's flags).
  std::string vehicle;              // a vehicle file: publishes the feasible floor
  double resolution_m = 0.05;       // --resolution
  int occupancy_every = 3;          // --occupancy-every
  std::string filters = "default";  // --filters default|none
  bool single_threaded = false;     // --single-threaded
  bool loop_closing = true;         // --no-loop-closing
  // Live.
  int queue = 3;                             // frames waiting at most; the oldest goes when behind
  double map_period_s = 1.0;                 // occupied voxels and the trajectory
  double floor_period_s = 5.0;               // the feasible floor
  std::string save_folder = "minemap-maps";  // ~save_map writes here
  bool save_on_exit = true;
};

}  // namespace minemap::ros_node
