// feedtune command-line program.
//
// Exit codes: 0 success (a run that diverged is still a result), 2 bad input or usage,
// 3 an identification whose fit failed (results written with their status, no plant block),
// 130 interrupted (partial results and checkpoint kept), 1 any other failure (I/O, internal).

#include "analysis/frequency_response.h"
#include "cli/command_support.h"
#include "cli/frequency_command.h"
#include "cli/identify_command.h"
#include "cli/identify_gantry_command.h"
#include "cli/progress.h"
#include "cli/tune_command.h"
#include "controller/registry.h"
#include "core/input_error.h"
#include "distributed/cluster.h"
#include "io/batch_results.h"
#include "io/results_json.h"
#include "io/scenario_json.h"
#include "io/study_json.h"

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <limits>
#include <string>

namespace {

using namespace feedtune;

constexpr int kExitInputError = 2;
constexpr int kExitFailure = 1;
constexpr int kExitInterrupted = 130;  // 128 + SIGINT, the shell convention

std::atomic<bool> g_interrupted{false};
extern "C" void on_sigint(int) { g_interrupted = true; }

void print_summary(const Scenario& scenario, const std::vector<ScenarioRun>& runs) {
  fmt::print("scenario {} ({}, {} s at Ts = {} s)\n", scenario.name, scenario.trajectory->name(),
             runs.empty() ? 0.0 : runs.front().summary.end_time_s, scenario.options.sample_time_s);
  fmt::print("{:<14} {:<13} {:>4} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9}\n", "controller",
             "status", "axis", "mean|e|um", "max|e|um", "conv_s", "energy_J", "excess_J", "peak_N");
  for (const ScenarioRun& run : runs) {
    const RunMetrics& m = run.summary.metrics;
    for (std::size_t i = 0; i < m.axes.size(); ++i) {
      const AxisMetrics& a = m.axes[i];
      fmt::print("{:<14} {:<13} {:>4} {:>10.4g} {:>10.4g} {:>10.4g} {:>10.2f} {:>9.3g} {:>9.1f}\n",
                 i == 0 ? run.controller_name : "", i == 0 ? to_string(run.summary.status) : "",
                 a.channel, a.tracking.mean_abs * 1e6, a.tracking.max_abs * 1e6,
                 a.convergence_time_s, a.energy.net(), a.energy.excess(), a.peak_force_n);
    }
    if (m.has_contour) {
      fmt::print("{:<14} {:<13} {:>4} rms contour {:.4g} um, max {:.4g} um\n", "", "", "",
                 m.contour.exact.rms * 1e6, m.contour.exact.max_abs * 1e6);
    }
    if (!run.summary.reason.empty()) fmt::print("{:<14} reason: {}\n", "", run.summary.reason);
    // Learning trials: the RMS tracking error of each channel and the contour error, by trial.
    for (std::size_t t = 0; t < run.trials.size(); ++t) {
      const RunMetrics& tm = run.trials[t].metrics;
      std::string row = fmt::format("{:<14} trial {:>3}", "", t + 1);
      for (const AxisMetrics& a : tm.axes)
        row += fmt::format("  rms {} {:.4g} um", a.channel, a.tracking.rms * 1e6);
      if (tm.has_contour) row += fmt::format("  contour {:.4g} um", tm.contour.exact.rms * 1e6);
      if (run.trials[t].status != RunStatus::kCompleted)
        row += fmt::format("  {}", to_string(run.trials[t].status));
      fmt::print("{}\n", row);
    }
  }
}

std::string log_path_for(const std::string& base, const std::string& controller, bool several) {
  if (!several) return base;
  const std::filesystem::path p(base);
  return (p.parent_path() / (p.stem().string() + "_" + controller + p.extension().string()))
      .string();
}

/// The --log file of each controller (one file per controller when there are several; empty
/// names without --log), claimed as outputs.
std::vector<std::string> claim_logs(OutputFiles& out, const std::string& log,
                                    const std::vector<std::string>& controllers) {
  // On the name given: the per-controller names derived from it ("-_pd") would pass as files.
  OutputFiles::refuse_stdout(log, "--log");
  std::vector<std::string> files;
  for (const std::string& name : controllers) {
    files.push_back(log.empty() ? "" : log_path_for(log, name, controllers.size() > 1));
    if (!log.empty()) out.claim(files.back(), "--log");
  }
  return files;
}

/// The folder that the files a results document names are relative to.
std::filesystem::path results_folder(const OutputFiles& out) {
  return out.results_to_stdout() ? std::filesystem::current_path()
                                 : std::filesystem::absolute(out.results_path()).parent_path();
}

struct SimulateArguments {
  std::string scenario, output, log;
  int log_every = 1, log_trial = 0;
  bool quiet = false, force = false, progress = false;
};

int run_simulate(const SimulateArguments& args) {
  Scenario scenario = load_scenario(args.scenario);
  OutputFiles out("simulate", {args.scenario}, args.force);
  out.claim_results(args.output, default_results_path(scenario.name, "simulate"));
  std::vector<std::string> names;
  for (const ScenarioController& c : scenario.controllers) names.push_back(c.name);
  const std::vector<std::string> log_files = claim_logs(out, args.log, names);
  if (args.log_trial > scenario.trials.trials) {
    throw InputError("command line", "--log-trial", std::to_string(args.log_trial),
                     fmt::format("the scenario runs {} trial(s)", scenario.trials.trials));
  }
  scenario.trials.log_trial = args.log_trial;
  if (!args.log.empty()) {
    scenario.options.log_every = args.log_every;
    // The file passed without a log; with it, only the log can be too large.
    if (const SizeCheck size = check_scenario_size(scenario); !size.ok()) {
      throw_size_error(size, nlohmann::json::object(), args.scenario, args.log_every);
    }
  }
  // Ctrl-C stops the run between samples; nothing is written then (exit 130).
  std::atomic<std::int64_t> samples_done{0};
  const bool progress = !args.quiet && (args.progress || isatty(STDERR_FILENO));
  scenario.options.monitor.cancel = &g_interrupted;
  if (progress) scenario.options.monitor.samples_done = &samples_done;
  std::vector<ScenarioRun> runs;
  {
    const InterruptScope interrupt(on_sigint);
    ProgressTicker ticker(samples_done, scenario_samples(scenario), "samples", progress);
    runs = run_scenario(scenario);
  }
  for (std::size_t i = 0; i < runs.size(); ++i)
    add_loop_figures(scenario, scenario.controllers[i], runs[i]);
  if (!runs.empty() && runs.back().summary.interrupted) {
    fmt::print(stderr, "interrupted: nothing written\n");
    return kExitInterrupted;
  }
  nlohmann::ordered_json results = simulation_results_json(scenario, runs, command_context(out));
  if (!args.log.empty()) {
    // Logs first, so a results file never names a log that is not there yet. Each run's
    // record names its log relative to the results file's folder (reports find it there).
    const std::filesystem::path folder = results_folder(out);
    for (std::size_t i = 0; i < runs.size(); ++i) {
      write_file_atomically(log_files[i], time_series_csv(runs[i].summary.log));
      results["runs"][i]["log_file"] =
          std::filesystem::absolute(log_files[i]).lexically_relative(folder).string();
      results["runs"][i]["log_every"] = args.log_every;
      results["runs"][i]["logged_trial"] = runs[i].logged_trial;
    }
  }
  out.write_results(results.dump(2) + "\n");
  if (!args.quiet) {
    print_summary(scenario, runs);
    if (!out.results_to_stdout()) fmt::print("results written to {}\n", out.results_path());
  }
  return 0;
}

struct BatchArguments {
  std::string study, output, csv;
  int jobs = 1;
  bool resume = false, restart = false, quiet = false, progress = false, force = false;
};

int run_batch_command(const BatchArguments& args) {
  const Study study = load_study(args.study);
  if (cluster::is_worker()) {  // rank 0 runs the command; a worker simulates its jobs
    cluster::serve(
        [&](int index, const std::vector<double>&) {
          return study.jobs.at(static_cast<std::size_t>(index));
        },
        args.jobs, study.jobs);
    return 0;
  }
  check_batch_memory(study.jobs, args.jobs, args.study);
  OutputFiles out("batch", {args.study}, args.force);
  const std::string default_path = default_results_path(study.name, "batch");
  out.claim_results(args.output, default_path);
  if (!args.csv.empty()) out.claim(args.csv, "--csv");
  const std::string checkpoint_path =
      claim_checkpoint(out, default_path, args.resume, args.restart);
  Checkpoint checkpoint(checkpoint_path, study, args.resume);
  std::vector<nlohmann::ordered_json> records = checkpoint.resumed();
  std::vector<bool> skip(study.jobs.size(), false);
  int already = 0;
  for (std::size_t i = 0; i < records.size(); ++i) {
    if (!records[i].is_null()) {
      skip[i] = true;
      ++already;
    }
  }
  const int total = static_cast<int>(study.jobs.size());
  if (!args.quiet) {
    fmt::print(stderr, "study {}: {} jobs{}, {} thread(s)\n", study.name, total,
               already ? fmt::format(" ({} already finished, resumed)", already) : "", args.jobs);
  }
  ProgressLine progress(total, !args.quiet && (args.progress || isatty(STDERR_FILENO)));
  int done = already;
  progress.update(done);
  BatchOptions options;
  options.threads = args.jobs;
  options.cancel = &g_interrupted;
  options.distributable = true;
  options.on_finished = [&](const JobResult& r) {
    nlohmann::ordered_json record = job_record(study.jobs[static_cast<std::size_t>(r.index)], r);
    checkpoint.append(record);
    records[static_cast<std::size_t>(r.index)] = std::move(record);
    progress.update(++done);
  };
  const InterruptScope interrupt(on_sigint);
  const BatchSummary summary = run_batch(study.jobs, skip, options);
  interrupt.end();
  progress.finish();
  if (!summary.callback_error.empty()) throw std::runtime_error(summary.callback_error);

  const bool complete = done == total;
  nlohmann::ordered_json results =
      batch_results_json(study, records, command_context(out, args.jobs), complete);
  if (!args.csv.empty()) {
    write_file_atomically(args.csv, batch_csv(study, records));
    results["csv_file"] =
        std::filesystem::absolute(args.csv).lexically_relative(results_folder(out)).string();
  }
  out.write_results(results.dump(2) + "\n");
  if (!args.quiet) fmt::print("{}", batch_table(results));
  if (!complete) {
    fmt::print(stderr,
               "interrupted: {} of {} jobs finished, partial results in {}; rerun with --resume to "
               "finish\n",
               done, total, out.results_path());
    return kExitInterrupted;
  }
  checkpoint.remove();
  if (!args.quiet && !out.results_to_stdout())
    fmt::print("results written to {}\n", out.results_path());
  return 0;
}

int run_gains(const std::string& type) {
  const std::vector<std::string> types = controller_types();
  if (std::find(types.begin(), types.end(), type) == types.end()) {
    throw InputError("command line", "gains TYPE", type,
                     fmt::format("expected a controller type: {}", fmt::join(types, ", ")));
  }
  const std::vector<GainSpec> specs = controller_gain_specs(type);
  fmt::print("{:<12} {:>12} {:>12} {:>12} {:>6}  {:<10} {}\n", "gain", "default", "lower", "upper",
             "scale", "unit", "meaning");
  for (const GainSpec& g : specs) {
    fmt::print("{:<12} {:>12.6g} {:>12.6g} {:>12.6g} {:>6}  {:<10} {}\n", g.name, g.default_value,
               g.lower, g.upper, g.scale == GainScale::kLog ? "log" : "lin", g.unit, g.doc);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // A run's metric buffers are megabytes, allocated before its first sample and freed after
  // its last. Above glibc's mmap threshold each would go back to the kernel and come back as
  // fresh zeroed pages at the next run, and the page faults took a tenth of a tuning job's
  // CPU time (`perf stat -e page-faults,task-clock`: 34k faults, 5.6 s, against 18k and 4.7 s
  // on realistic_set.json with these settings). Keep such blocks in the heap for reuse.
  mallopt(M_MMAP_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 1024 * 1024 * 1024);
  const cluster::Session mpi(argc, argv);  // a no-op unless started as one of several MPI ranks
  CLI::App app{"feedtune: simulate, benchmark and tune motion controllers for feed drives"};
  app.require_subcommand(1);

  app.set_version_flag("--version", version_text(), "Print the version and git revision");
  // Every option's help shows its default.
  app.option_defaults()->always_capture_default();

  SimulateArguments sim_args;
  // `trials` is a thin alias of `simulate` (learning trials are a property of a scenario).
  CLI::App* simulate = app.add_subcommand("simulate", "Run every controller of a scenario file");
  CLI::App* trials = app.add_subcommand("trials", "Alias of simulate (kept for gantry scenarios)");
  for (CLI::App* command : {simulate, trials}) {
    command->add_option("scenario", sim_args.scenario, "Scenario JSON file")->required();
    add_output_option(command, sim_args.output, "results/<scenario name>_simulate.json");
    command->add_option("--log", sim_args.log, "Write a CSV time series (one file per controller)");
    command->add_option("--log-every", sim_args.log_every, "Keep every n-th sample in the log")
        ->check(at_least_one());
    command
        ->add_option("--log-trial", sim_args.log_trial,
                     "With learning trials: the trial to log, 1-based (0: the last)")
        ->check(CLI::Range(0, std::numeric_limits<int>::max()));
    add_force_flag(command, sim_args.force);
    command->add_flag("-q,--quiet", sim_args.quiet, "Print nothing on success");
    command->add_flag("--progress", sim_args.progress,
                      "Show progress even when stderr is not a terminal");
  }

  BatchArguments batch_args;
  CLI::App* batch =
      app.add_subcommand("batch", "Run every job of a study (scenario matrix) in parallel");
  batch->add_option("study", batch_args.study, "Study JSON file")->required();
  add_output_option(batch, batch_args.output, "results/<study name>_batch.json");
  batch->add_option("--jobs", batch_args.jobs, "Threads")->check(thread_count());
  batch->add_flag("--resume", batch_args.resume,
                  "Continue an interrupted study from its checkpoint");
  batch->add_flag("--restart", batch_args.restart,
                  "Discard an earlier run's checkpoint and start over");
  batch->add_option("--csv", batch_args.csv, "Also write a flat CSV, one row per job");
  add_force_flag(batch, batch_args.force);
  batch->add_flag("-q,--quiet", batch_args.quiet, "Print nothing on success");
  batch->add_flag("--progress", batch_args.progress,
                  "Show progress even when stderr is not a terminal");

  IdentifyArguments identify_args;
  CLI::App* identify = register_identify(app, identify_args);
  IdentifyGantryArguments identify_gantry_args;
  CLI::App* identify_gantry = register_identify_gantry(app, identify_gantry_args);

  TuneArguments tune_args;
  CLI::App* tune = register_tune(app, tune_args);

  FrequencyArguments frequency_args;
  CLI::App* frequency = register_frequency(app, frequency_args);

  std::string gains_type;
  CLI::App* gains = app.add_subcommand("gains", "List a controller type's gains and bounds");
  gains->add_option("type", gains_type, "Controller type")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    // Usage errors in the house format, like every other bad input.
    std::cerr << "feedtune: error: command line: " << e.what()
              << "\nRun with --help for more information.\n";
    return kExitInputError;
  }

  if (cluster::is_worker() && !batch->parsed() && !tune->parsed())
    return 0;  // rank 0 runs these alone
  try {
    if (simulate->parsed() || trials->parsed()) return run_simulate(sim_args);
    if (gains->parsed()) return run_gains(gains_type);
    if (batch->parsed()) return run_batch_command(batch_args);
    if (identify->parsed()) return run_identify(identify_args);
    if (identify_gantry->parsed()) return run_identify_gantry(identify_gantry_args);
    if (tune->parsed()) return run_tune(tune_args);
    if (frequency->parsed()) return run_frequency(frequency_args);
  } catch (const InputError& e) {
    if (!cluster::is_worker()) std::cerr << "feedtune: error: " << e.what() << "\n";  // once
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
