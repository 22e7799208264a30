#pragma once
// Progress lines on stderr, shared by the commands: a count of finished jobs (batch), or the
// samples a long simulation or gantry run has reached, polled from the run's counter.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

namespace feedtune {

/// One line on stderr, rewritten in place. Without a unit: "[done/total] r jobs/s, t s left";
/// with one (counts too large to read, such as samples): "[ 42.0%] 4.2e+06 of 1e+07 samples,
/// 2.1e+06 samples/s, 3 s left". Disabled, it prints nothing.
class ProgressLine {
 public:
  ProgressLine(std::int64_t total, bool enabled, std::string unit = {});
  void update(std::int64_t done);
  void finish();

 private:
  std::int64_t total_;
  bool enabled_;
  std::string unit_;
  std::chrono::steady_clock::time_point start_;
};

/// Shows a counter that running threads advance (RunMonitor::samples_done) on a ProgressLine
/// from its own thread, four times a second, and once more (and a newline) when stopped or
/// destroyed. Disabled, it starts no thread.
class ProgressTicker {
 public:
  ProgressTicker(const std::atomic<std::int64_t>& counter, std::int64_t total, std::string unit,
                 bool enabled);
  ~ProgressTicker();
  ProgressTicker(const ProgressTicker&) = delete;
  ProgressTicker& operator=(const ProgressTicker&) = delete;
  void stop();

 private:
  const std::atomic<std::int64_t>& counter_;
  ProgressLine line_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace feedtune
