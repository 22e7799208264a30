#include "cli/tune_command.h"

#include "batch/engine.h"
#include "cli/command_support.h"
#include "core/input_error.h"
#include "distributed/cluster.h"
#include "io/checkpoint.h"
#include "io/results_json.h"
#include "population_search.h"
#include "tune_json.h"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <limits>

namespace feedtune {

namespace {

constexpr int kExitInterrupted = 130;
std::atomic<bool> g_tune_interrupted{false};
extern "C" void on_tune_sigint(int) { g_tune_interrupted = true; }

/// One status line on stderr, rewritten in place: evaluations, feasible count, front size,
/// hypervolume so far, rate and time left.
class TuneProgress {
 public:
  TuneProgress(int total, int already, bool enabled)
      : total_(total),
        done_(already),
        already_(already),
        enabled_(enabled),
        start_(std::chrono::steady_clock::now()) {}
  void update(const Evaluation& e) {
    ++done_;
    feasible_ += e.feasible;
    if (e.feasible) {
      points_.push_back(e.objectives);
    }
    if (!enabled_) return;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double rate = elapsed > 0.0 ? (done_ - already_) / elapsed : 0.0;
    const double left = rate > 0.0 ? std::max(0, total_ - done_) / rate : 0.0;
    fmt::print(stderr, "\r[{:>{}}/{}] feasible {} | front {} | {:.2f} eval/s | ~{:.0f} s left   ",
               done_, std::to_string(total_).size(), total_, feasible_,
               non_dominated(points_).size(), rate, left);
    std::fflush(stderr);
  }
  void finish() {
    if (enabled_) fmt::print(stderr, "\n");
  }

 private:
  int total_, done_, already_;
  int feasible_ = 0;
  bool enabled_;
  std::vector<ObjectiveVector> points_;
  std::chrono::steady_clock::time_point start_;
};

void print_front(const TuningJob& job, const TuningResult& r) {
  std::vector<std::string> metrics, described, scales;
  for (const ObjectiveSpec& o : job.objectives) {
    metrics.push_back(to_string(o.metric));
    described.push_back(fmt::format("{} {}", to_string(o.how), metrics.back()));
    scales.push_back(o.log_scale ? fmt::format("log10 {}", metrics.back()) : metrics.back());
  }
  fmt::print(
      "tuning job {} ({}): {} evaluations ({} feasible, {} more answered from the archive), {} "
      "runs, {:.1f} s\n",
      job.name, job.controller_type, r.archive.size(),
      [&] {
        int n = 0;
        for (const Evaluation& e : r.archive) n += e.feasible;
        return n;
      }(),
      r.archive_hits, r.runs.size(), r.wall_time_s);
  fmt::print("front ({} points): {}\n", r.front.size(), fmt::join(described, " vs "));
  std::string header = fmt::format("  {:>5}", "eval");
  for (const std::string& m : metrics) header += fmt::format(" {:>14}", m.substr(0, 14));
  for (const GainSpec& s : job.free_gains.specs())
    header += fmt::format(" {:>11}", s.name.substr(0, 11));
  fmt::print("{}\n", header);
  auto row = [&](const char* tag, int i) {
    if (i < 0) return;
    const Evaluation& e = r.archive[static_cast<std::size_t>(i)];
    std::string line = fmt::format("{:<2}{:>5}", tag, i);
    for (const double f : e.objectives) line += fmt::format(" {:>14.6g}", f);
    for (const double g : e.gains) line += fmt::format(" {:>11.4g}", g);
    fmt::print("{}\n", line);
  };
  for (const int i : r.front) row(i == r.knee ? "K" : "", i);
  fmt::print("reference gains:\n");
  row("R", r.reference);
  if (r.reference >= 0 && !r.archive[static_cast<std::size_t>(r.reference)].feasible) {
    fmt::print("  (the reference gains are infeasible: {})\n",
               r.archive[static_cast<std::size_t>(r.reference)].reason);
  }
  int dominating = 0;
  if (r.reference >= 0 && r.archive[static_cast<std::size_t>(r.reference)].feasible) {
    for (const int i : r.front)
      dominating += dominates(r.archive[static_cast<std::size_t>(i)].objectives,
                              r.archive[static_cast<std::size_t>(r.reference)].objectives);
  }
  fmt::print("front points dominating the reference gains: {}\n", dominating);
  fmt::print(
      "hypervolume {:.6g} in the declared scale ({}; reference point {:.6g}); raw {:.6g} "
      "in objective units (reference point {:.6g})\n",
      r.hypervolume, fmt::join(scales, " x "), fmt::join(r.scaled_reference_point, ", "),
      r.hypervolume_raw, fmt::join(r.reference_point, ", "));
}

}  // namespace

CLI::App* register_tune(CLI::App& app, TuneArguments& args) {
  CLI::App* tune = app.add_subcommand(
      "tune",
      "Tune a controller's gains: Pareto front of 2 or 3 objectives (contour error, energy, ...)");
  tune->add_option("job", args.job, "Tuning job JSON file (tuner/README.md)")->required();
  add_output_option(tune, args.output, "results/<job name>_tune.json");
  tune->add_option("--jobs", args.threads, "Threads")->check(thread_count());
  tune->add_option("--evaluations", args.evaluations,
                   "Override the job's evaluation budget (0: the job's)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  tune->add_option("--algorithm", args.algorithm,
                   "Override the job's search algorithm (e.g. random, for a yardstick)")
      ->check(CLI::IsMember(job_algorithm_names()));
  tune->add_flag("--resume", args.resume, "Continue an interrupted tuning job from its checkpoint");
  tune->add_flag("--restart", args.restart, "Discard an earlier run's checkpoint and start over");
  add_force_flag(tune, args.force);
  tune->add_flag("-q,--quiet", args.quiet, "Print nothing on success");
  tune->add_flag("--progress", args.progress, "Show progress even when stderr is not a terminal");
  return tune;
}

int run_tune(const TuneArguments& args) {
  TuningJob job = load_tuning_job(args.job);
  if (cluster::is_worker()) {  // rank 0 runs the search; a worker simulates its scenarios
    const Evaluator evaluator(job);
    cluster::serve(
        [&](int index, const std::vector<double>& x) { return evaluator.job_at(x, index); },
        args.threads, job.scenario_set.jobs);
    return 0;
  }
  check_batch_memory(job.scenario_set.jobs, args.threads, args.job);
  if (!args.algorithm.empty()) {
    set_job_algorithm(job.search, args.algorithm, /*keep_share=*/false);
    job.fingerprint += "-a" + args.algorithm;
  }
  if (args.evaluations > 0) {
    if (job.search.algorithm != SearchAlgorithm::kRandom &&
        args.evaluations < job.search.front_points) {
      throw InputError("command line", "--evaluations", std::to_string(args.evaluations),
                       fmt::format("expected at least one evaluation per front point ({})",
                                   job.search.front_points));
    }
    job.budget.evaluations = args.evaluations;
    job.fingerprint += fmt::format("-e{}", args.evaluations);
    choose_default_algorithm(job.search, job.budget.evaluations);
  }
  if (const std::string why =
          population_rule_violation(job.search.algorithm, job.search.population,
                                    population_budget(job.search, job.budget.evaluations));
      !why.empty()) {
    // The job file passed its own check: an override made the combination impossible.
    const bool budget = args.evaluations > 0;
    throw InputError("command line", budget ? "--evaluations" : "--algorithm",
                     budget ? std::to_string(args.evaluations) : args.algorithm, why);
  }
  OutputFiles out("tune", {args.job}, args.force);
  const std::string default_path = default_results_path(job.name, "tune");
  out.claim_results(args.output, default_path);
  // The chosen points as a scenario, beside the results (not written with -o -).
  std::string points_file;
  if (!out.results_to_stdout()) {
    const std::filesystem::path out_path(out.results_path());
    points_file = (out_path.parent_path() / (out_path.stem().string() + "_points.json")).string();
    out.claim(points_file, "-o (the points scenario beside the results)");
  }
  JsonlCheckpoint checkpoint(claim_checkpoint(out, default_path, args.resume, args.restart),
                             "job_fingerprint", job.fingerprint, args.resume, {{"job", job.name}});
  TuningOptions options;
  // Over MPI the scenarios go to the workers: rank 0 runs as many searches at once as the
  // workers have threads (the results do not depend on it), so a phase keeps them all busy.
  options.threads = cluster::active() ? args.threads * (cluster::size() - 1) : args.threads;
  options.cancel = &g_tune_interrupted;
  for (const nlohmann::ordered_json& line : checkpoint.resumed()) {
    try {
      options.resumed.push_back(evaluation_from_json(line));
    } catch (const std::invalid_argument&) {
      break;  // a damaged record ends what can be trusted
    }
  }
  const int total = job.budget.evaluations + 1;
  if (!args.quiet) {
    fmt::print(stderr,
               "tuning {} ({}, {} free gains) over {} scenario(s): {} evaluations with {}{}, {} "
               "thread(s)\n",
               job.name, job.controller_type, job.free_gains.size(), job.scenario_set.jobs.size(),
               total, to_string(job.search.algorithm),
               options.resumed.empty()
                   ? ""
                   : fmt::format(" ({} from the checkpoint)", options.resumed.size()),
               args.threads);
  }
  TuneProgress progress(total, static_cast<int>(options.resumed.size()),
                        !args.quiet && (args.progress || isatty(STDERR_FILENO)));
  options.on_evaluation = [&](const Evaluation& e) {
    checkpoint.append(evaluation_to_json(job, e));
    progress.update(e);
  };
  g_tune_interrupted = false;
  const InterruptScope interrupt(on_tune_sigint);
  const TuningResult result = run_tuning(job, options);
  interrupt.end();
  progress.finish();

  std::string points_relative;
  if (result.reference >= 0 && !points_file.empty()) {
    write_file_atomically(points_file, chosen_points_scenario(job, result).dump(2) + "\n");
    points_relative =
        std::filesystem::absolute(points_file)
            .lexically_relative(std::filesystem::absolute(out.results_path()).parent_path())
            .string();
  }
  out.write_results(
      tuning_results_json(job, result, command_context(out, args.threads), points_relative)
          .dump(2) +
      "\n");
  if (!args.quiet) print_front(job, result);
  if (!result.complete) {
    fmt::print(
        stderr,
        "interrupted after {} evaluations: partial results in {}; rerun with --resume to finish\n",
        result.archive.size(), out.results_path());
    return kExitInterrupted;
  }
  checkpoint.remove();
  if (!args.quiet && !out.results_to_stdout()) {
    fmt::print("results written to {}; chosen points as a scenario: {}\n", out.results_path(),
               points_file);
  }
  return 0;
}

}  // namespace feedtune
