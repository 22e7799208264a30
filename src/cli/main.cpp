// feedtune command-line program.
//
// Exit codes: 0 success (a run that diverged is still a result), 2 bad input or usage,
// 1 any other failure (I/O, internal error).

#include "controller/registry.h"
#include "core/input_error.h"
#include "io/results_json.h"
#include "io/scenario_json.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <string>

namespace {

using namespace feedtune;

constexpr int kExitInputError = 2;
constexpr int kExitFailure = 1;

void print_summary(const Scenario& scenario, const std::vector<ScenarioRun>& runs) {
  fmt::print("scenario {} ({}, {} s at Ts = {} s)\n", scenario.name, scenario.trajectory->name(),
             runs.empty() ? 0.0 : runs.front().summary.end_time_s, scenario.options.sample_time_s);
  fmt::print("{:<14} {:<13} {:>4} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9}\n", "controller", "status",
             "axis", "mean|e|um", "max|e|um", "conv_s", "energy_J", "excess_J", "peak_N");
  for (const ScenarioRun& run : runs) {
    const RunMetrics& m = run.summary.metrics;
    for (std::size_t i = 0; i < m.axes.size(); ++i) {
      const AxisMetrics& a = m.axes[i];
      fmt::print("{:<14} {:<13} {:>4} {:>10.4g} {:>10.4g} {:>10.4g} {:>10.2f} {:>9.3g} {:>9.1f}\n",
                 i == 0 ? run.controller_name : "", i == 0 ? to_string(run.summary.status) : "",
                 i == 0 ? "x" : "y", a.tracking.mean_abs * 1e6, a.tracking.max_abs * 1e6,
                 a.convergence_time_s, a.energy.net(), a.energy.excess(), a.peak_force_n);
    }
    if (m.has_contour) {
      fmt::print("{:<14} {:<13} {:>4} rms contour {:.4g} um, max {:.4g} um\n", "", "", "",
                 m.contour.exact.rms * 1e6, m.contour.exact.max_abs * 1e6);
    }
    if (!run.summary.reason.empty()) fmt::print("{:<14} reason: {}\n", "", run.summary.reason);
  }
}

std::string log_path_for(const std::string& base, const std::string& controller, bool several) {
  if (!several) return base;
  const std::filesystem::path p(base);
  return (p.parent_path() / (p.stem().string() + "_" + controller + p.extension().string())).string();
}

int run_simulate(const std::string& scenario_path, std::string output, const std::string& log_path,
                 int log_every, bool quiet) {
  Scenario scenario = load_scenario(scenario_path);
  if (output.empty()) output = (std::filesystem::path("results") / (scenario.name + ".json")).string();
  if (!log_path.empty()) scenario.options.log_every = log_every;
  const std::vector<ScenarioRun> runs = run_scenario(scenario);
  const nlohmann::ordered_json context = make_context({{"cli11", CLI11_VERSION}});
  const nlohmann::ordered_json results = simulation_results_json(scenario, runs, context);
  write_file_atomically(output, results.dump(2) + "\n");
  if (!log_path.empty()) {
    for (const ScenarioRun& run : runs) {
      write_file_atomically(log_path_for(log_path, run.controller_name, runs.size() > 1),
                            time_series_csv(run.summary.log));
    }
  }
  if (!quiet) {
    print_summary(scenario, runs);
    fmt::print("results written to {}\n", output);
  }
  return 0;
}

int run_gains(const std::string& type) {
  const std::vector<GainSpec> specs = controller_gain_specs(type);
  fmt::print("{:<12} {:>12} {:>12} {:>12} {:>6}  {:<10} {}\n", "gain", "default", "lower", "upper",
             "scale", "unit", "meaning");
  for (const GainSpec& s : specs) {
    fmt::print("{:<12} {:>12.6g} {:>12.6g} {:>12.6g} {:>6}  {:<10} {}\n", s.name, s.default_value,
               s.lower, s.upper, s.scale == GainScale::kLog ? "log" : "lin", s.unit, s.doc);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"feedtune: simulate, benchmark and tune motion controllers for feed drives"};
  app.require_subcommand(1);

  std::string scenario_path, output, log_path;
  int log_every = 1;
  bool quiet = false;
  CLI::App* simulate = app.add_subcommand("simulate", "Run every controller of a scenario file");
  simulate->add_option("scenario", scenario_path, "Scenario JSON file")->required();
  simulate->add_option("-o,--output", output, "Results JSON (default results/<scenario name>.json)");
  simulate->add_option("--log", log_path, "Write a CSV time series (one file per controller)");
  simulate->add_option("--log-every", log_every, "Keep every n-th sample in the log")
      ->check(CLI::PositiveNumber);
  simulate->add_flag("-q,--quiet", quiet, "Print nothing on success");

  std::string gains_type;
  CLI::App* gains = app.add_subcommand("gains", "List a controller type's gains and bounds");
  gains->add_option("type", gains_type, "Controller type")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitInputError;
  }

  try {
    if (simulate->parsed()) return run_simulate(scenario_path, output, log_path, log_every, quiet);
    if (gains->parsed()) return run_gains(gains_type);
  } catch (const InputError& e) {
    std::cerr << "feedtune: error: " << e.what() << "\n";
    return kExitInputError;
  } catch (const std::invalid_argument& e) {
    std::cerr << "feedtune: error: " << e.what() << "\n";
    return kExitInputError;
  } catch (const std::exception& e) {
    std::cerr << "feedtune: failure: " << e.what() << "\n";
    return kExitFailure;
  }
  return 0;
}
