#include "cli_support.hpp"

#include <spdlog/spdlog.h>

#include <iostream>
#include <system_error>

#include "minemap/core/error.hpp"

namespace minemap::app {

namespace fs = std::filesystem;

fs::path recording_camera_file(const fs::path& recording) { return recording / "camera.yaml"; }

io::RigConfig recording_rig(const std::string& camera_option, const fs::path& recording) {
  if (!camera_option.empty()) {
    if (const std::optional<io::RigConfig> named = io::named_rig(camera_option)) {
      spdlog::info("camera: {} (named)", camera_option);
      return *named;
    }
    if (!fs::exists(camera_option)) {
      throw InputError(at_file(camera_option, "no such camera file, nor a named camera (" +
                                                  std::string(io::kRigNames) + ")"));
    }
    return io::read_rig_config(camera_option);
  }
  if (!fs::is_directory(recording))
    throw InputError(at_file(recording, "recording folder not found"));
  const fs::path own = recording_camera_file(recording);
  if (!fs::exists(own)) {
    throw InputError(at_file(own, "not found: give the camera with --camera FILE or --camera " +
                                      std::string(io::kRigNames)));
  }
  spdlog::info("camera: {} (the recording's own)", own.string());
  return io::read_rig_config(own);
}

void require_camera(const std::string& camera_option, const fs::path& recording) {
  std::error_code error;  // at parse time nothing may throw but CLI11's errors
  if (!camera_option.empty() || !fs::is_directory(recording, error)) return;
  if (fs::exists(recording_camera_file(recording), error) || error) return;
  throw CLI::ValidationError("--camera",
                             "required: " + recording_camera_file(recording).string() +
                                 " does not exist; give a camera/rig file or a named camera (" +
                                 std::string(io::kRigNames) + ")");
}

void require_recording(const std::string& dataset, const std::string& bag, bool bags) {
  if (dataset.empty() && bag.empty())
    throw CLI::RequiredError(bags ? "--dataset (or --bag)" : "--dataset");
}

std::string camera_option_help() {
  return "Camera/rig YAML or JSON, or a named camera (" + std::string(io::kRigNames) +
         "); default: the recording's own camera.yaml, required when it has none";
}

void print_json(const nlohmann::json& value) { std::cout << value.dump(2) << std::endl; }

}  // namespace minemap::app
