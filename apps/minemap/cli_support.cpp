#include "cli_support.hpp"

#include <iostream>

namespace minemap::app {

io::RigConfig rig_or_tum_default(const std::string& camera_file) {
  return camera_file.empty() ? io::tum_freiburg1_rig() : io::read_rig_config(camera_file);
}

void print_json(const nlohmann::json& value) { std::cout << value.dump(2) << std::endl; }

}  // namespace minemap::app
