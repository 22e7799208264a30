#include "batch/job_pool.h"

#include <algorithm>
#include <chrono>

namespace feedtune {

JobPool::JobPool(int threads) {
  for (int i = 0; i < std::max(1, threads); ++i) workers_.emplace_back([this] { work(); });
}

JobPool::~JobPool() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  queued_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void JobPool::work() {
  std::unique_lock lock(mutex_);
  while (true) {
    queued_.wait(lock, [&] { return stopping_ || !tasks_.empty(); });
    if (stopping_) return;
    Task task = std::move(tasks_.front());
    tasks_.pop_front();
    ++task.call->running;
    lock.unlock();
    JobResult result = run_job(*task.job);  // never throws: a throwing job is a failed result
    lock.lock();
    --task.call->running;
    task.call->inbox.push_back(std::move(result));
    task.call->wake.notify_one();
  }
}

BatchSummary JobPool::run(const std::vector<BatchJob>& jobs, const std::vector<bool>& skip,
                          const BatchOptions& options) {
  auto call = std::make_shared<Call>();
  BatchSummary summary;
  std::unique_lock lock(mutex_);
  int outstanding = 0;
  for (const BatchJob& job : jobs) {
    if (!skip.empty() && skip[static_cast<std::size_t>(job.index)]) continue;
    tasks_.push_back({&job, call});
    ++outstanding;
  }
  queued_.notify_all();
  bool stopped = false;
  while (outstanding > 0) {
    if (!stopped && ((options.cancel && options.cancel->load()) || !summary.callback_error.empty())) {
      // No new job of this call starts; the running ones finish and are reported.
      const auto before = static_cast<int>(tasks_.size());
      std::erase_if(tasks_, [&](const Task& t) { return t.call == call; });
      outstanding -= before - static_cast<int>(tasks_.size());
      stopped = true;
      summary.cancelled = summary.callback_error.empty();
      continue;
    }
    if (call->inbox.empty()) {
      // Wakes for a result, and at least every 20 ms to look at the cancel flag.
      call->wake.wait_for(lock, std::chrono::milliseconds(20));
      continue;
    }
    JobResult result = std::move(call->inbox.front());
    call->inbox.pop_front();
    --outstanding;
    lock.unlock();
    if (summary.callback_error.empty()) {
      try {
        if (options.on_finished) options.on_finished(result);
      } catch (const std::exception& e) {
        summary.callback_error = e.what();
      } catch (...) {
        summary.callback_error = "unknown exception";
      }
    }
    ++summary.finished;
    lock.lock();
  }
  return summary;
}

}  // namespace feedtune
