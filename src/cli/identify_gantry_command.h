#pragma once
// `feedtune identify-gantry LOG.csv [LOG2.csv ...] [-o OUT.json] [--validate HELDOUT.csv]
// [--estimator equation|simulation] [--masses-known | --estimate-masses] [--gantry FILE.json]`:
// the gantry's carriage friction and flexure parameters with confidence intervals from logs of
// `feedtune trials --log`, or a machine's logs with their columns and units mapped (README,
// "System identification", "Gantry").
//
// Wiring into main():
//   IdentifyGantryArguments identify_gantry_args;
//   CLI::App* identify_gantry = register_identify_gantry(app, identify_gantry_args);
//   ...
//   if (identify_gantry->parsed()) return run_identify_gantry(identify_gantry_args);
// run_identify_gantry throws feedtune::InputError for bad input (logs, options, the --gantry
// file), std::invalid_argument for logs that cannot identify the gantry (no excitation),
// std::runtime_error for I/O failures; it returns 0 otherwise. Nothing is written unless
// identification succeeds.

#include "cli/identification_options.h"

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace feedtune {

struct IdentifyGantryArguments {
  EstimationArguments estimation;  ///< logs, output and the shared estimator options
  LogFormatArguments format;       ///< columns and units of the carriages x1, x2, y
  std::string gantry;              ///< file with a `gantry` block: geometry, masses, v_s
  bool masses_known = false;       ///< explicit form of the default
  bool estimate_masses = false;
};

/// Adds the `identify-gantry` subcommand with its options bound to `args`; returns it.
CLI::App* register_identify_gantry(CLI::App& app, IdentifyGantryArguments& args);

/// Runs gantry identification; prints the estimates (unless quiet) and writes the results JSON.
int run_identify_gantry(const IdentifyGantryArguments& args);

}  // namespace feedtune
