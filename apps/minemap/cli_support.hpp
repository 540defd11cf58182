#pragma once
// Small helpers shared by the subcommands (flag parsing lives only in apps/).

#include <CLI/CLI.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "minemap/io/camera_config.hpp"

namespace minemap::app {

// The file a recording's own camera is in: FOLDER/camera.yaml (minemap sim, depth stereo).
[[nodiscard]] std::filesystem::path recording_camera_file(const std::filesystem::path& recording);

// The camera of a recording, never a silent default: --camera (a camera/rig file, or a name
// of io::named_rig such as "tum-fr1"), else the recording's camera.yaml. Throws InputError
// when the recording folder or the named file is missing or malformed.
[[nodiscard]] io::RigConfig recording_rig(const std::string& camera_option,
                                          const std::filesystem::path& recording);

// At parse time: --camera is required when the recording (if it exists) has no camera.yaml.
// Throws CLI::ValidationError (a usage error, exit 2).
void require_camera(const std::string& camera_option, const std::filesystem::path& recording);

// At parse time: one recording, --dataset or (bags: this minemap reads them) --bag
// (CLI::RequiredError, exit 2, when neither).
void require_recording(const std::string& dataset, const std::string& bag, bool bags);

// The help text of a --camera option.
[[nodiscard]] std::string camera_option_help();

// Prints JSON on stdout (one object, 2-space indent).
void print_json(const nlohmann::json& value);

}  // namespace minemap::app
