#pragma once
// A fixed set of threads that runs the jobs of many concurrent run_batch calls from one
// queue. The tuner's searches of a phase each evaluate one gain vector at a time, a few
// scenarios each; with a thread per search and the spare threads per search (OpenMP, nested),
// a core idled whenever a phase had fewer active searches than threads. With the pool, every
// search of a phase runs at once and their scenarios share the threads (BatchOptions::pool).
// Results do not depend on it: a job's result is a function of the job.

#include "batch/engine.h"

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace feedtune {

class JobPool {
 public:
  explicit JobPool(int threads);
  ~JobPool();
  JobPool(const JobPool&) = delete;
  JobPool& operator=(const JobPool&) = delete;

  /// run_batch's contract (batch/engine.h), on the pool's threads: `on_finished` is called in
  /// the calling thread, serialised, in completion order; after `cancel`, queued jobs of this
  /// call are dropped and the running ones finish and are reported. `options.threads` is
  /// ignored. Any number of threads may call it at once.
  BatchSummary run(const std::vector<BatchJob>& jobs, const std::vector<bool>& skip, const BatchOptions& options);

  int threads() const { return static_cast<int>(workers_.size()); }

 private:
  struct Call {
    std::deque<JobResult> inbox;
    int running = 0;  // taken by a worker, not yet in the inbox
    std::condition_variable wake;
  };
  struct Task {
    const BatchJob* job;
    std::shared_ptr<Call> call;
  };
  void work();

  std::mutex mutex_;
  std::condition_variable queued_;
  std::deque<Task> tasks_;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace feedtune
