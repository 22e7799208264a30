#include "trajectory/sampled_trajectory.h"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace feedtune {

SampledTrajectory::SampledTrajectory(TrajectoryPtr path, double sample_time_s, std::int64_t samples)
    : path_(std::move(path)), ts_(sample_time_s), samples_(samples) {
  if (!path_ || !(ts_ > 0.0) || samples_ < 0) {
    throw std::invalid_argument("SampledTrajectory: need a path, Ts > 0 and samples >= 0");
  }
  at_.resize(static_cast<std::size_t>(samples_ + 1));
  mid_.resize(static_cast<std::size_t>(samples_));
  for (std::int64_t k = 0; k <= samples_; ++k) {
    at_[static_cast<std::size_t>(k)] = path_->evaluate(sample_instant(k, ts_));
    if (k < samples_) mid_[static_cast<std::size_t>(k)] = path_->evaluate(interval_midpoint(k, ts_));
  }
}

double SampledTrajectory::table_bytes(std::int64_t samples) {
  return (2.0 * static_cast<double>(samples) + 1.0) * static_cast<double>(sizeof(PathSample));
}

PathSample SampledTrajectory::evaluate(double t) const {
  const double steps = t / ts_;
  // Only an exact grid or midpoint time is answered from the table; anything else, a NaN
  // included (the comparisons fail), goes to the path.
  if (steps >= 0.0 && steps <= static_cast<double>(samples_) + 1.0) {
    const auto k = static_cast<std::int64_t>(std::llround(steps));
    if (k <= samples_ && sample_instant(k, ts_) == t) return at_[static_cast<std::size_t>(k)];
    // A midpoint's steps lie within rounding of k + 1/2, never near an integer: floor is k.
    const auto m = static_cast<std::int64_t>(std::floor(steps));
    if (m < samples_ && interval_midpoint(m, ts_) == t) return mid_[static_cast<std::size_t>(m)];
  }
  return path_->evaluate(t);
}

}  // namespace feedtune
