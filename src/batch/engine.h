#pragma once
// The batch engine: a pure parallel map job -> result over many scenarios.
//
// Jobs are validated (parsed into Scenarios) before run_batch is called. Results are kept by
// job index, so the output does not depend on the thread count or completion order. No
// exception leaves the parallel region: a job that throws is recorded as failed with the
// message.

#include "sim/scenario.h"

#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace feedtune {

/// One cell of a study: a scenario with exactly one controller, and the factor labels that
/// placed it in the study (for example {"plants", "heavy"}).
struct BatchJob {
  int index = 0;
  std::vector<std::pair<std::string, std::string>> labels;
  std::string document;  ///< the job's scenario JSON: `feedtune simulate` reruns it alone
  Scenario scenario;
};

struct JobResult {
  int index = 0;
  bool failed = false;     ///< the job threw (message in reason); status is then meaningless
  SimulationSummary summary;  ///< the headline: the last trial
  std::vector<SimulationSummary> trials;  ///< every trial when the scenario learns over trials
};

struct BatchOptions {
  int threads = 1;
  /// Called once per finished job, serialised (never concurrently), in completion order.
  std::function<void(const JobResult&)> on_finished;
  /// Checked before each job starts; when set, no new job starts and running ones finish.
  const std::atomic<bool>* cancel = nullptr;
  /// The jobs may run on the worker ranks of an MPI job (distributed/cluster.h) when this
  /// process is its rank 0: each worker rebuilds job i from (i, job_parameters) with the job
  /// factory it serves. False: always in this process (jobs a worker could not rebuild).
  bool distributable = false;
  /// What a worker's factory needs beside the job index (the tuner: the normalised gains).
  std::vector<double> job_parameters;
};

struct BatchSummary {
  int finished = 0;       ///< jobs run by this call
  bool cancelled = false; ///< stopped early by `cancel`
  /// Non-empty when on_finished threw (for example a checkpoint could not be written): no
  /// job started after that.
  std::string callback_error;
};

/// Each job was checked alone when it was parsed; `threads` of them run at once. Throws
/// InputError(file, "--jobs", ...) when the `threads` largest jobs' per-sample buffers
/// (run_footprint) exceed the smallest memory_limit_bytes of the jobs, with the estimate.
void check_batch_memory(const std::vector<BatchJob>& jobs, int threads, const std::string& file);

/// Runs one job in this thread; an exception becomes a failed result with its message.
JobResult run_job(const BatchJob& job);

/// Runs every job whose index is not marked in `skip` (size = jobs.size(), or empty): on the
/// worker ranks when `options.distributable` and this is rank 0 of an MPI job of several
/// ranks, else in `options.threads` OpenMP threads. Either way the results are the same.
BatchSummary run_batch(const std::vector<BatchJob>& jobs, const std::vector<bool>& skip,
                       const BatchOptions& options);

}  // namespace feedtune
