// minemap: depth camera recordings to a map a mining machine can plan in.
// Exit codes: 0 ok, 1 failure (bad input, failed stage), 2 usage error.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <iostream>
#include <opencv2/core/utils/logger.hpp>

#include "bag_support.hpp"
#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"minemap: depth camera recordings to a feasible-domain map for mining equipment"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "minemap 0.1.0");
  bool verbose = false, quiet = false;
  app.add_flag("-v,--verbose", verbose, "Log debug messages");
  app.add_flag("-q,--quiet", quiet, "Log warnings and errors only");
  minemap::app::Action action;
  minemap::app::add_eval_command(app, action);
  minemap::app::add_cloud_command(app, action);
  minemap::app::add_run_command(app, action);
  minemap::app::add_demo_command(app, action);
  minemap::app::add_slam_command(app, action);
  minemap::app::add_vocab_command(app, action);
  minemap::app::add_map_command(app, action);
  minemap::app::add_feasible_command(app, action);
  minemap::app::add_sim_command(app, action);
  minemap::app::add_calib_command(app, action);
  minemap::app::add_depth_command(app, action);
  minemap::app::add_bench_command(app, action);
  minemap::app::add_dataset_command(app, action);

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }

  spdlog::set_default_logger(spdlog::stderr_color_mt("minemap"));
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  spdlog::set_level(verbose ? spdlog::level::debug
                    : quiet ? spdlog::level::warn
                            : spdlog::level::info);
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  try {
    if (action) action();
  } catch (const std::exception& e) {
    std::cerr << "minemap: error: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
