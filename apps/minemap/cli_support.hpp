#pragma once
// Small helpers shared by the subcommands (flag parsing lives only in apps/).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "minemap/io/camera_config.hpp"

namespace minemap::app {

// The rig from --camera, or TUM Freiburg-1 when none is given.
[[nodiscard]] io::RigConfig rig_or_tum_default(const std::string& camera_file);

// Prints JSON on stdout (one object, 2-space indent).
void print_json(const nlohmann::json& value);

}  // namespace minemap::app
