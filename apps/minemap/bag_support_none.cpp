// Without ROS 1 at build time: no --bag flags and no `dataset` command (bag_support.hpp).

#include <stdexcept>

#include "bag_support.hpp"

namespace minemap::app {

bool bags_supported() { return false; }

void add_bag_options(CLI::App&, BagOptions&, CLI::Option*) {}

OpenedRecording open_bag(const BagOptions& options, const std::string&) {
  throw std::logic_error(options.bag + ": this minemap is built without ROS 1");
}

void add_dataset_command(CLI::App&, Action&) {}

}  // namespace minemap::app
