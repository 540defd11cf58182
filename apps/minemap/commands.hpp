#pragma once
// Each subcommand registers itself on the root CLI11 app. Parsing only chooses
// the action; main() runs it after logging is configured.

#include <CLI/CLI.hpp>
#include <functional>

namespace minemap::app {

using Action = std::function<void()>;

void add_eval_command(CLI::App& root, Action& action);
void add_cloud_command(CLI::App& root, Action& action);
void add_demo_command(CLI::App& root, Action& action);
void add_slam_command(CLI::App& root, Action& action);
void add_map_command(CLI::App& root, Action& action);
void add_sim_command(CLI::App& root, Action& action);
void add_calib_command(CLI::App& root, Action& action);
void add_depth_command(CLI::App& root, Action& action);
void add_bench_command(CLI::App& root, Action& action);
void add_feasible_command(CLI::App& root, Action& action);
void add_run_command(CLI::App& root, Action& action);
void add_vocab_command(CLI::App& root, Action& action);

}  // namespace minemap::app
