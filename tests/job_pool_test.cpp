// The shared job pool (batch/job_pool.h): concurrent callers get exactly the results their
// jobs give alone, a throwing job is a failed result, and cancelling drops a call's queued
// jobs while its running ones finish and are reported.

#include "batch/job_pool.h"
#include "io/batch_results.h"
#include "io/study_json.h"

#include <gtest/gtest.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

namespace feedtune {
namespace {

const Study& study() {
  static const Study s = load_study(std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/studies/baseline_matrix.json");
  return s;
}

std::string record(const BatchJob& job, const JobResult& r) {
  nlohmann::ordered_json j = job_record(job, r);
  j.erase("wall_time_s");
  return j.dump();
}

TEST(JobPool, ConcurrentCallersGetTheResultsTheirJobsGiveAlone) {
  const std::vector<BatchJob> jobs(study().jobs.begin(), study().jobs.begin() + 8);
  std::vector<std::string> alone;
  for (const BatchJob& job : jobs) alone.push_back(record(job, run_job(job)));
  JobPool pool(2);
  constexpr int kCallers = 3;
  std::vector<std::vector<std::string>> got(kCallers, std::vector<std::string>(jobs.size()));
  std::vector<BatchSummary> summaries(kCallers);
  std::vector<std::thread> callers;
  for (int c = 0; c < kCallers; ++c) {
    callers.emplace_back([&, c] {
      BatchOptions options;
      options.on_finished = [&, c](const JobResult& r) {
        got[static_cast<std::size_t>(c)][static_cast<std::size_t>(r.index)] = record(jobs[static_cast<std::size_t>(r.index)], r);
      };
      summaries[static_cast<std::size_t>(c)] = pool.run(jobs, {}, options);
    });
  }
  for (std::thread& t : callers) t.join();
  for (int c = 0; c < kCallers; ++c) {
    EXPECT_EQ(summaries[static_cast<std::size_t>(c)].finished, static_cast<int>(jobs.size()));
    EXPECT_FALSE(summaries[static_cast<std::size_t>(c)].cancelled);
    EXPECT_EQ(got[static_cast<std::size_t>(c)], alone) << "caller " << c;
  }
}

TEST(JobPool, AThrowingJobIsAFailedResultAndSkippedJobsDoNotRun) {
  std::vector<BatchJob> jobs(study().jobs.begin(), study().jobs.begin() + 3);
  jobs[1].scenario.options.sample_time_s *= 2.0;  // the controller's differs: simulate() throws
  JobPool pool(2);
  std::vector<JobResult> results(jobs.size());
  std::vector<int> seen(jobs.size(), 0);
  BatchOptions options;
  options.on_finished = [&](const JobResult& r) {
    results[static_cast<std::size_t>(r.index)] = r;
    ++seen[static_cast<std::size_t>(r.index)];
  };
  const BatchSummary s = pool.run(jobs, {false, false, true}, options);
  EXPECT_EQ(s.finished, 2);
  EXPECT_EQ(seen, (std::vector<int>{1, 1, 0}));
  EXPECT_FALSE(results[0].failed);
  EXPECT_TRUE(results[1].failed);
  EXPECT_NE(results[1].summary.reason.find("sample time"), std::string::npos) << results[1].summary.reason;
}

TEST(JobPool, CancelDropsQueuedJobsAndReportsTheRunningOnes) {
  const std::vector<BatchJob>& jobs = study().jobs;
  JobPool pool(1);
  std::atomic<bool> cancel{false};
  int reported = 0;
  BatchOptions options;
  options.cancel = &cancel;
  options.on_finished = [&](const JobResult&) {
    ++reported;
    cancel = true;  // after the first result: the job running then still finishes
  };
  const BatchSummary s = pool.run(jobs, {}, options);
  EXPECT_TRUE(s.cancelled);
  EXPECT_EQ(s.finished, reported);
  EXPECT_GE(reported, 1);
  EXPECT_LE(reported, 2);  // the first, and the one the single thread had taken by then
  // The pool stays usable.
  BatchOptions again;
  int count = 0;
  again.on_finished = [&](const JobResult&) { ++count; };
  EXPECT_EQ(pool.run({jobs.front()}, {}, again).finished, 1);
  EXPECT_EQ(count, 1);
}

}  // namespace
}  // namespace feedtune
