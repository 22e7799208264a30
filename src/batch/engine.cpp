#include "batch/engine.h"

#include <omp.h>

#include <exception>

namespace feedtune {

BatchSummary run_batch(const std::vector<BatchJob>& jobs, const std::vector<bool>& skip,
                       const BatchOptions& options) {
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
    JobResult result;
    result.index = job.index;
    try {
      const ScenarioController& c = job.scenario.controllers.front();
      result.summary = simulate(job.scenario.truth, job.scenario.disturbances, *job.scenario.trajectory,
                                *c.controller, job.scenario.options);
    } catch (const std::exception& e) {
      result.failed = true;
      result.summary.reason = e.what();
    } catch (...) {
      result.failed = true;
      result.summary.reason = "unknown exception";
    }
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
