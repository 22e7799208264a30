#include "cli/progress.h"

#include <fmt/format.h>

#include <cstdio>

namespace feedtune {

ProgressLine::ProgressLine(std::int64_t total, bool enabled, std::string unit)
    : total_(total),
      enabled_(enabled),
      unit_(std::move(unit)),
      start_(std::chrono::steady_clock::now()) {}

void ProgressLine::update(std::int64_t done) {
  if (!enabled_) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const auto d = static_cast<double>(done), total = static_cast<double>(total_);
  const double rate = elapsed > 0.0 ? d / elapsed : 0.0;
  const double left = rate > 0.0 ? (total - d) / rate : 0.0;
  if (unit_.empty()) {
    fmt::print(stderr, "\r[{:>{}}/{}] {:.2f} jobs/s, {:.0f} s left   ", done,
               std::to_string(total_).size(), total_, rate, left);
  } else {
    fmt::print(stderr, "\r[{:5.1f}%] {:.3g} of {:.3g} {}, {:.3g} {}/s, {:.0f} s left   ",
               total > 0.0 ? 100.0 * d / total : 100.0, d, total, unit_, rate, unit_, left);
  }
  std::fflush(stderr);
}

void ProgressLine::finish() {
  if (enabled_) fmt::print(stderr, "\n");
}

ProgressTicker::ProgressTicker(const std::atomic<std::int64_t>& counter, std::int64_t total,
                               std::string unit, bool enabled)
    : counter_(counter), line_(total, enabled, std::move(unit)) {
  if (!enabled) return;
  thread_ = std::thread([this] {
    std::unique_lock lock(mutex_);
    do {
      line_.update(counter_.load(std::memory_order_relaxed));
    } while (!wake_.wait_for(lock, std::chrono::milliseconds(250), [this] { return stopping_; }));
  });
}

void ProgressTicker::stop() {
  if (!thread_.joinable()) return;
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  thread_.join();
  line_.update(counter_.load(std::memory_order_relaxed));
  line_.finish();
}

ProgressTicker::~ProgressTicker() { stop(); }

}  // namespace feedtune
