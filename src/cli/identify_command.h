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

#include "cli/identification_options.h"

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace feedtune {

struct IdentifyArguments {
  EstimationArguments estimation;  ///< logs, output and the shared estimator options
  LogFormatArguments format;       ///< columns and units
  // The axis model.
  double friction_velocity_scale = 1e-5;
  bool sign_friction = false;
  bool stribeck = false;
  double stribeck_velocity = 1e-3;
};

/// Adds the `identify` subcommand with its options bound to `args`; returns it.
CLI::App* register_identify(CLI::App& app, IdentifyArguments& args);

/// Runs identification; prints the estimates (unless quiet) and writes the results JSON.
int run_identify(const IdentifyArguments& args);

}  // namespace feedtune
