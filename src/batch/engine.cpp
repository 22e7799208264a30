#include "batch/engine.h"

#include "analysis/frequency_response.h"
#include "core/input_error.h"
#include "distributed/cluster.h"

#include <fmt/format.h>
#include <omp.h>

#include <algorithm>
#include <exception>
#include <functional>
#include <limits>
#include <optional>

namespace feedtune {

void check_batch_memory(const std::vector<BatchJob>& jobs, int threads, const std::string& file) {
  std::vector<double> bytes;
  double limit = std::numeric_limits<double>::infinity();
  for (const BatchJob& job : jobs) {
    const Scenario& s = job.scenario;
    const auto signals = static_cast<int>(s.controllers.front().controller->signal_names().size());
    bytes.push_back(run_footprint(s.options, *s.trajectory, s.truth->channels(), signals,
                                  static_cast<int>(s.truth->state_names().size()))
                        .bytes());
    limit = std::min(limit, s.options.memory_limit_bytes);
  }
  const std::size_t at_once =
      std::min(bytes.size(), static_cast<std::size_t>(std::max(threads, 1)));
  std::partial_sort(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(at_once),
                    bytes.end(), std::greater<>());
  double total = 0.0;
  for (std::size_t i = 0; i < at_once; ++i) total += bytes[i];
  if (total <= limit) return;
  throw InputError(
      file, "--jobs", std::to_string(threads),
      fmt::format("{} jobs at once keep about {} of per-sample buffers (the largest job {}), more "
                  "than the bound of {} (memory_limit_gib {:.4g}): use fewer --jobs, shorter "
                  "durations or larger sample times, or raise memory_limit_gib",
                  at_once, human_bytes(total), human_bytes(bytes.front()), human_bytes(limit),
                  limit / kBytesPerGib));
}

namespace {

/// The job's run for simulate_lanes(), or nothing when it must run alone: learning trials
/// (each trial waits on the one before), or a run simulate() would refuse (run alone, the
/// refusal becomes the job's failure as it always has).
std::optional<LaneRun> lane_run(const BatchJob& job) {
  const Scenario& s = job.scenario;
  if (s.trials.trials != 1 || s.controllers.size() != 1) return std::nullopt;
  const Controller& controller = *s.controllers.front().controller;
  if (!validate(s.options, *s.truth, controller, *s.trajectory).empty() ||
      !validate(s.trials, s.options.sample_time_s).empty()) {
    return std::nullopt;
  }
  return LaneRun{s.truth.get(), &s.disturbances, s.trajectory.get(), &controller, &s.options, nullptr};
}

/// Runs `make_run`'s result through the frequency figures into a job result; an exception
/// becomes a failed result with its message.
template <class MakeRun>
JobResult job_result(const BatchJob& job, MakeRun make_run) {
  JobResult result;
  result.index = job.index;
  try {
    ScenarioRun run = make_run();
    add_loop_figures(job.scenario, job.scenario.controllers.front(), run);
    result.summary = std::move(run.summary);
    result.trials = std::move(run.trials);
  } catch (const std::exception& e) {
    result.failed = true;
    result.summary.reason = e.what();
  } catch (...) {
    result.failed = true;
    result.summary.reason = "unknown exception";
  }
  return result;
}

}  // namespace

JobResult run_job(const BatchJob& job) {
  return job_result(job, [&] { return run_controller(job.scenario, job.scenario.controllers.front()); });
}

std::vector<JobResult> run_jobs_in_lanes(const std::vector<const BatchJob*>& jobs) {
  std::vector<JobResult> results;
  std::vector<LaneRun> runs;
  std::vector<const BatchJob*> lane_jobs;
  for (const BatchJob* job : jobs) {
    if (const std::optional<LaneRun> run = lane_run(*job);
        run && (runs.empty() || lane_compatible(runs.front(), *run)) && runs.size() < kMaxLanes) {
      runs.push_back(*run);
      lane_jobs.push_back(job);
    } else {
      results.push_back(run_job(*job));
    }
  }
  if (runs.empty()) return results;
  std::vector<SimulationSummary> summaries;
  std::string error;
  try {
    summaries = simulate_lanes(runs);
  } catch (const std::exception& e) {
    error = e.what();
  }
  for (std::size_t l = 0; l < lane_jobs.size(); ++l) {
    const BatchJob& job = *lane_jobs[l];
    if (!error.empty()) {
      // Every lane was validated, so this is unexpected: each job on its own says which.
      results.push_back(run_job(job));
      continue;
    }
    results.push_back(job_result(job, [&] {
      ScenarioRun run;
      run.controller_name = job.scenario.controllers.front().name;
      run.logged_trial = job.scenario.options.log_every > 0 ? 1 : 0;
      run.summary = std::move(summaries[l]);
      return run;
    }));
  }
  return results;
}

std::vector<std::vector<int>> lane_groups(const std::vector<BatchJob>& jobs,
                                          const std::vector<int>& pending, int lanes, int threads) {
  // Groups of lane_compatible() jobs in index order, no larger than `lanes`, and as even as
  // the count allows while every thread gets a group: 9 jobs on 2 threads are 3 groups of 3
  // (the slowest thread runs 2 groups), not 4 + 4 + 1.
  const std::size_t width = static_cast<std::size_t>(std::clamp(lanes, 1, static_cast<int>(kMaxLanes)));
  std::vector<std::vector<int>> buckets;  // compatible jobs, in index order
  std::vector<std::optional<LaneRun>> heads;
  for (int index : pending) {
    const std::optional<LaneRun> run = lane_run(jobs[static_cast<std::size_t>(index)]);
    std::size_t b = 0;
    while (b < buckets.size() && !(run && heads[b] && lane_compatible(*heads[b], *run))) ++b;
    if (!run || b == buckets.size()) {
      buckets.push_back({});
      heads.push_back(run);
      b = buckets.size() - 1;
    }
    buckets[b].push_back(index);
  }
  std::vector<std::vector<int>> groups;
  const std::size_t per_thread =
      (pending.size() + static_cast<std::size_t>(std::max(threads, 1)) - 1) /
      static_cast<std::size_t>(std::max(threads, 1));
  for (const std::vector<int>& bucket : buckets) {
    const std::size_t most = std::max<std::size_t>(1, std::min(width, per_thread));
    const std::size_t count = (bucket.size() + most - 1) / most;
    const std::size_t size = (bucket.size() + count - 1) / count;
    for (std::size_t i = 0; i < bucket.size(); i += size) {
      groups.emplace_back(bucket.begin() + static_cast<std::ptrdiff_t>(i),
                          bucket.begin() + static_cast<std::ptrdiff_t>(std::min(i + size, bucket.size())));
    }
  }
  return groups;
}

BatchSummary run_batch(const std::vector<BatchJob>& jobs, const std::vector<bool>& skip,
                       const BatchOptions& options) {
  if (options.distributable && cluster::distributes())
    return cluster::run_remote(jobs, skip, options);
  std::vector<int> pending;
  for (const BatchJob& job : jobs) {
    if (skip.empty() || !skip[static_cast<std::size_t>(job.index)]) pending.push_back(job.index);
  }
  const int threads = options.threads < 1 ? 1 : options.threads;
  const std::vector<std::vector<int>> groups = lane_groups(jobs, pending, options.lanes, threads);
  BatchSummary summary;
  std::atomic<int> finished{0};
  std::atomic<bool> stopped{false};
  std::atomic<bool> callback_failed{false};
  const auto n = static_cast<long>(groups.size());

#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (long k = 0; k < n; ++k) {
    if ((options.cancel && options.cancel->load()) || callback_failed.load()) {
      stopped = true;
      continue;
    }
    std::vector<const BatchJob*> group;
    for (int index : groups[static_cast<std::size_t>(k)]) group.push_back(&jobs[static_cast<std::size_t>(index)]);
    const std::vector<JobResult> results = run_jobs_in_lanes(group);
#pragma omp critical(feedtune_batch_finished)
    {
      for (const JobResult& result : results) {
        try {
          if (options.on_finished && !callback_failed.load()) options.on_finished(result);
        } catch (const std::exception& e) {
          // The callback writes checkpoints; a failure there must not cross the OpenMP region.
          if (!callback_failed.exchange(true)) summary.callback_error = e.what();
        } catch (...) {
          if (!callback_failed.exchange(true)) summary.callback_error = "unknown exception";
        }
        ++finished;
      }
    }
  }
  summary.finished = finished.load();
  summary.cancelled = stopped.load() && summary.callback_error.empty();
  return summary;
}

}  // namespace feedtune
