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

JobResult run_job(const BatchJob& job) {
  JobResult result;
  result.index = job.index;
  try {
    ScenarioRun run = run_controller(job.scenario, job.scenario.controllers.front());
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

BatchSummary run_batch(const std::vector<BatchJob>& jobs, const std::vector<bool>& skip,
                       const BatchOptions& options) {
  if (options.distributable && cluster::distributes())
    return cluster::run_remote(jobs, skip, options);
  std::vector<int> pending;
  for (const BatchJob& job : jobs) {
    if (skip.empty() || !skip[static_cast<std::size_t>(job.index)]) pending.push_back(job.index);
  }
  BatchSummary summary;
  std::atomic<int> finished{0};
  std::atomic<bool> stopped{false};
  std::atomic<bool> callback_failed{false};
  const auto n = static_cast<long>(pending.size());
  const int threads = options.threads < 1 ? 1 : options.threads;

#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (long k = 0; k < n; ++k) {
    if ((options.cancel && options.cancel->load()) || callback_failed.load()) {
      stopped = true;
      continue;
    }
    const BatchJob& job = jobs[static_cast<std::size_t>(pending[static_cast<std::size_t>(k)])];
    const JobResult result = run_job(job);
#pragma omp critical(feedtune_batch_finished)
    {
      try {
        if (options.on_finished) options.on_finished(result);
      } catch (const std::exception& e) {
        // The callback writes checkpoints; a failure there must not cross the OpenMP region.
        if (!callback_failed.exchange(true)) summary.callback_error = e.what();
      } catch (...) {
        if (!callback_failed.exchange(true)) summary.callback_error = "unknown exception";
      }
    }
    ++finished;
  }
  summary.finished = finished.load();
  summary.cancelled = stopped.load() && summary.callback_error.empty();
  return summary;
}

}  // namespace feedtune
