#pragma once
// `feedtune identify LOG.csv [LOG2.csv ...] [-o results/NAME.json] [--validate HELDOUT.csv]`:
// plant parameters with confidence intervals from recorded logs (README, "System
// identification").
//
// Wiring into main():
//   IdentifyArguments identify_args;
//   CLI::App* identify = register_identify(app, identify_args);
//   ...
//   if (identify->parsed()) return run_identify(identify_args);
// run_identify throws feedtune::InputError for bad input (logs, options), std::invalid_argument
// for logs that cannot identify the plant (no excitation), std::runtime_error for I/O failures;
// it returns 0 otherwise. Nothing is written unless identification succeeds.

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace feedtune {

struct IdentifyArguments {
  std::vector<std::string> logs;         ///< estimation logs
  std::vector<std::string> validate;     ///< held-out logs (fit only)
  std::string output;                    ///< default results/<first log stem>_identify.json
  std::string estimator = "simulation";  ///< simulation | equation
  // Log format.
  std::vector<std::string> axes;  ///< axis names; default: x, y as found (pos_x, pos_y)
  std::string time_column = "t";
  std::string time_unit = "s";        ///< s | ms | us
  std::string position_unit = "m";    ///< m | mm | um | counts
  double encoder_resolution_m = 0.0;  ///< m per count (counts)
  std::vector<std::string> position_columns, force_columns, current_columns,
      velocity_columns;                      ///< AXIS=COLUMN
  std::vector<std::string> force_constants;  ///< AXIS=N_PER_A or one value for every axis
  double interval_tolerance = 0.01;
  int minimum_samples = 200;
  // Model and estimators.
  double friction_velocity_scale = 1e-5;
  bool sign_friction = false;
  bool stribeck = false;
  double stribeck_velocity = 1e-3;
  std::string loss = "none";  ///< none | huber | cauchy
  double loss_threshold = 0.0;
  double filter_hz = 50.0;
  double min_speed = 2e-3;
  double segment_s = 0.05;
  int substeps = 4;
  double continuity_weight = 100.0;
  int max_iterations = 30;
  double holdout_fraction = 0.0;
  double confidence = 0.95;
  int threads = 1;
  bool quiet = false;
};

/// Adds the `identify` subcommand with its options bound to `args`; returns it.
CLI::App* register_identify(CLI::App& app, IdentifyArguments& args);

/// Runs identification; prints the estimates (unless quiet) and writes the results JSON.
int run_identify(const IdentifyArguments& args);

}  // namespace feedtune
