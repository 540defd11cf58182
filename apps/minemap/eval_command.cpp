// `minemap eval ape|rpe GT EST`: trajectory error with evo's definitions.

#include <spdlog/spdlog.h>

#include <cstdio>
#include <iostream>
#include <map>
#include <memory>

#include "cli_support.hpp"
#include "commands.hpp"
#include "minemap/core/error.hpp"
#include "minemap/eval/trajectory_metrics.hpp"
#include "minemap/io/trajectory_io.hpp"
#include "minemap/report/figure.hpp"

namespace minemap::app {

namespace {

struct EvalOptions {
  bool relative = false;  // rpe
  std::string reference_file, estimate_file, plot_file, plane = "xy";
  double max_difference_s = 0.01, offset_s = 0.0, delta = 1.0, delta_tolerance = 0.1;
  std::string align = "none", relation = "trans", delta_unit = "f";
  int n_to_align = -1;
  bool all_pairs = false, pairs_from_reference = false, json = false;
};

const std::map<std::string, eval::Alignment> kAlignments = {{"none", eval::Alignment::kNone},
                                                            {"se3", eval::Alignment::kSe3},
                                                            {"sim3", eval::Alignment::kSim3}};
const std::map<std::string, eval::PoseRelation> kRelations = {
    {"trans", eval::PoseRelation::kTranslation},
    {"rot", eval::PoseRelation::kRotationChordal},
    {"angle_deg", eval::PoseRelation::kRotationAngleDeg},
    {"angle_rad", eval::PoseRelation::kRotationAngleRad},
    {"full", eval::PoseRelation::kFullTransformation}};

nlohmann::json to_json(const eval::ErrorStatistics& s) {
  return {{"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median}, {"std", s.std},
          {"min", s.min},   {"max", s.max},   {"sse", s.sse},       {"pairs", s.pairs}};
}

void write_plot(const EvalOptions& o, const eval::PoseErrorResult& r) {
  const int a = o.plane[0] - 'x', b = o.plane[1] - 'x';
  report::Series reference{"reference", {}, {120, 120, 120}, true};
  report::Series estimate{"estimate (aligned)", {}, {31, 119, 180}, false};
  for (std::size_t i = 0; i < r.pairs.reference.size(); ++i) {
    const Eigen::Vector3d& p = r.pairs.reference[i].translation();
    const Eigen::Vector3d& q = r.pairs.estimate[i].translation();
    reference.points.emplace_back(p[a], p[b]);
    estimate.points.emplace_back(q[a], q[b]);
  }
  report::Series error{o.relative ? "RPE" : "APE", {}, {214, 39, 40}, false};
  for (std::size_t i = 0; i < r.errors.size(); ++i) {
    error.points.emplace_back(r.timestamps_s[i] - r.timestamps_s.front(), r.errors[i]);
  }
  const std::string axis_a(1, o.plane[0]), axis_b(1, o.plane[1]);
  report::write_figure(o.plot_file,
                       {{"Trajectory, " + o.plane + " plane",
                         axis_a + " [m]",
                         axis_b + " [m]",
                         {reference, estimate},
                         true},
                        {std::string(o.relative ? "RPE" : "APE") + " over time (rmse " +
                             std::to_string(r.statistics.rmse).substr(0, 7) + ")",
                         "t [s]",
                         "error (" + o.relation + ")",
                         {error},
                         false}});
}

Trajectory read_trajectory(const std::string& file) {
  Trajectory trajectory = io::read_tum_trajectory(file);
  if (trajectory.empty()) throw InputError(at_file(file, "holds no poses"));
  return trajectory;
}

void run_eval(const EvalOptions& o) {
  const Trajectory reference = read_trajectory(o.reference_file);
  const Trajectory estimate = read_trajectory(o.estimate_file);
  const eval::AssociationConfig association{o.max_difference_s, o.offset_s};
  eval::PoseErrorResult result;
  if (o.relative) {
    eval::RpeConfig config;
    config.association = association;
    config.alignment = kAlignments.at(o.align);
    config.n_to_align = o.n_to_align;
    config.relation = kRelations.at(o.relation);
    config.delta = o.delta;
    config.delta_unit = o.delta_unit == "m" ? eval::DeltaUnit::kMeters : eval::DeltaUnit::kFrames;
    config.all_pairs = o.all_pairs;
    config.relative_delta_tolerance = o.delta_tolerance;
    config.pairs_from_reference = o.pairs_from_reference;
    result = eval::compute_rpe(reference, estimate, config);
  } else {
    result = eval::compute_ape(
        reference, estimate,
        {association, kAlignments.at(o.align), o.n_to_align, kRelations.at(o.relation)});
  }
  if (!o.plot_file.empty()) write_plot(o, result);
  const eval::ErrorStatistics& s = result.statistics;
  if (o.json) {
    nlohmann::json out = to_json(s);
    out["metric"] = o.relative ? "rpe" : "ape";
    out["relation"] = o.relation;
    out["alignment"] = o.align;
    out["scale"] = result.alignment.scale;
    print_json(out);
    return;
  }
  std::printf("%s w.r.t. %s, alignment %s (%zu pairs)\n", o.relative ? "RPE" : "APE",
              o.relation.c_str(), o.align.c_str(), s.pairs);
  std::printf(
      "  rmse   %.6f\n  mean   %.6f\n  median %.6f\n  std    %.6f\n  min    %.6f\n"
      "  max    %.6f\n  sse    %.6f\n",
      s.rmse, s.mean, s.median, s.std, s.min, s.max, s.sse);
  if (o.align == "sim3") std::printf("  scale  %.6f\n", result.alignment.scale);
}

void add_metric(CLI::App& eval, Action& action, bool relative) {
  auto options = std::make_shared<EvalOptions>();
  options->relative = relative;
  CLI::App* sub =
      eval.add_subcommand(relative ? "rpe" : "ape", relative ? "Relative pose error (evo_rpe)"
                                                             : "Absolute pose error (evo_ape)");
  sub->add_option("reference", options->reference_file, "Ground truth, TUM format")->required();
  sub->add_option("estimate", options->estimate_file, "Estimate, TUM format")->required();
  sub->add_option("--t-max-diff", options->max_difference_s,
                  "Maximum time difference for association [s]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--t-offset", options->offset_s, "Offset added to the estimate's timestamps [s]")
      ->capture_default_str();
  sub->add_option("--align", options->align, "Alignment of the estimate: none, se3 or sim3")
      ->capture_default_str()
      ->check(CLI::IsMember({"none", "se3", "sim3"}));
  sub->add_option("--n-to-align", options->n_to_align,
                  "Align on the first N pairs only (default all)");
  sub->add_option("--relation", options->relation,
                  "Pose relation: trans, rot, angle_deg, angle_rad, full")
      ->capture_default_str()
      ->check(CLI::IsMember({"trans", "rot", "angle_deg", "angle_rad", "full"}));
  if (relative) {
    sub->add_option("--delta", options->delta, "Distance between the poses of a pair")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    sub->add_option("--delta-unit", options->delta_unit, "f (frames) or m (metres)")
        ->capture_default_str()
        ->check(CLI::IsMember({"f", "m"}));
    sub->add_flag("--all-pairs", options->all_pairs,
                  "Use overlapping pairs starting at every pose");
    sub->add_option("--delta-tol", options->delta_tolerance,
                    "With --all-pairs in metres: keep a pair whose path length is within "
                    "delta x this of delta (evo's --delta_tol)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    sub->add_flag("--pairs-from-reference", options->pairs_from_reference,
                  "Choose the pairs on the reference's path (default: the estimate's, as evo)");
  }
  sub->add_flag("--json", options->json, "Print one JSON object with the statistics");
  sub->add_option("--plot", options->plot_file, "Write a plot (.png or .svg)");
  sub->add_option("--plot-plane", options->plane, "Plane of the top view")
      ->capture_default_str()
      ->check(CLI::IsMember({"xy", "xz", "yz"}));
  sub->callback([options, &action] {
    if (options->relative && options->delta_unit == "f" && options->delta < 1.0) {
      throw CLI::ValidationError("--delta", "a delta in frames must be at least 1");
    }
    action = [options] { run_eval(*options); };
  });
}

}  // namespace

void add_eval_command(CLI::App& root, Action& action) {
  CLI::App* eval = root.add_subcommand("eval", "Evaluate trajectories against ground truth");
  eval->require_subcommand(1);
  add_metric(*eval, action, false);
  add_metric(*eval, action, true);
}

}  // namespace minemap::app
