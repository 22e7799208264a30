#pragma once
// `feedtune tune JOB.json [-o results/NAME.json] [--jobs N] [--resume|--restart] [--evaluations N]`:
// the Pareto front of contour error against energy for a controller over a scenario set
// (tuner/README.md).
//
// Wiring into main():
//   TuneArguments tune_args;
//   CLI::App* tune = register_tune(app, tune_args);
//   ...
//   if (tune->parsed()) return run_tune(tune_args);
// run_tune throws InputError for a bad job file or checkpoint, std::runtime_error for I/O;
// returns 0, or 130 when interrupted (partial results written, checkpoint kept).

#include <CLI/CLI.hpp>

#include <string>

namespace feedtune {

struct TuneArguments {
  std::string job;
  std::string output;    ///< default results/<job name>_tune.json; "-" for stdout
  int threads = 1;
  int evaluations = 0;   ///< > 0: overrides the job's budget
  std::string algorithm; ///< non-empty: overrides the job's search algorithm
  bool resume = false;
  bool restart = false;  ///< discard an earlier run's checkpoint
  bool force = false;    ///< replace output files another command or input wrote
  bool quiet = false;
  bool progress = false;
};

CLI::App* register_tune(CLI::App& app, TuneArguments& args);
int run_tune(const TuneArguments& args);

}  // namespace feedtune
