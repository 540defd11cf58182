#pragma once
// The node's parameters onto the config structs `minemap run` uses, and the live run made
// from them. Compiled as C++20 (it sees the pipeline's config); the header includes only
// what the C++17 ROS code may.

#include <memory>
#include <optional>

#include "minemap/geometry/camera.hpp"
#include "minemap/pipeline/live_run.hpp"
#include "node_parameters.hpp"

namespace minemap::ros_node {

// The camera: parameters.camera when set (a rig file or a named camera), else the CameraInfo
// intrinsics (depth registered to colour). Throws InputError naming the parameter or file.
// The run's config from the parameters and that camera; throws InputError naming the bad
// parameter (a vehicle file that does not read, a filter chain that does not exist).
[[nodiscard]] std::unique_ptr<pipeline::LiveRun> make_live_run(
    const NodeParameters& parameters, const std::optional<PinholeCamera>& camera_info,
    pipeline::LiveCallbacks callbacks);

}  // namespace minemap::ros_node
