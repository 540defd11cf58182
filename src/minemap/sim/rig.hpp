#pragma once
// The simulated camera rig: OAK-D Pro-like cameras and a smooth 30 Hz trajectory
// along a roadway's centre line, vehicle-mounted or handheld.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "minemap/geometry/camera.hpp"
#include "minemap/geometry/rigid3.hpp"
#include "minemap/io/camera_config.hpp"

namespace minemap::sim {

enum class RigMount { kVehicle, kHandheld };

struct RigMotionConfig {
  RigMount mount = RigMount::kVehicle;
  double speed_mps = 1.5;
  double rate_hz = 30.0;
  bool out_and_back = false;  // drive to the end, turn on the spot, drive back
  std::uint64_t seed = 7;
  int max_frames = 0;  // 0: the whole route
  // A closed route (the loop layout) is driven this many times round: 1.25 goes on a quarter
  // past the start, over ground already seen, as a loop-closing test needs.
  double laps = 1.0;
  // Multiplies the frequencies of the yaw, pitch and roll wobble, so that the turn between two
  // frames grows in proportion at the same amplitude: 1 is the ordinary motion (handheld at most
  // about 1 degree per frame at 30 Hz); 5 is a hand that shakes the camera as in TUM fr1_rpy
  // (several degrees per frame).
  double shake = 1.0;
  // Throws InputError naming the value at fault.
  void validate() const;
};

// The colour camera (depth is registered to it): 640x480, about 69 degrees wide.
[[nodiscard]] PinholeCamera oak_rgb_camera();
// The rectified mono pair: 640x400, 75 mm baseline, left camera = rig frame origin.
[[nodiscard]] io::StereoPair oak_stereo_pair();
// The rig file written with each recording: depth registered to RGB, 5000 units/m.
[[nodiscard]] io::RigConfig oak_rig(bool with_stereo);

// Rotation from the optical frame (x right, y down, z forward) to the body frame
// (x forward, y left, z up).
[[nodiscard]] Eigen::Matrix3d body_from_optical();

// The pose world_from_camera (optical frame) at any time t (s) of the motion rig_trajectory
// samples, defined at any t: before 0 and past the route's end the same formulas go on, the
// path clamped at its ends. Used for what is exposed between frame times: rolling-shutter
// rows, delayed depth.
using RigMotion = std::function<Rigid3d(double t_s)>;
[[nodiscard]] RigMotion rig_motion(const std::vector<Eigen::Vector2d>& route_xy, bool closed,
                                   const RigMotionConfig& config);

// Poses world_from_camera (optical frame) at rate_hz along the route polyline
// (floor level, z = 0). Throws InputError if the route is shorter than 4 m.
[[nodiscard]] Trajectory rig_trajectory(const std::vector<Eigen::Vector2d>& route_xy, bool closed,
                                        const RigMotionConfig& config);

}  // namespace minemap::sim
