#pragma once
// A trajectory with its samples on one run's time grid computed once and kept: what a tuning
// job's scenarios need at every evaluation (the reference does not depend on the gains).
//
// The simulator asks for the path at t_k = k Ts and at the interval midpoints t_k + Ts / 2,
// computed by sample_instant() and interval_midpoint() below; SampledTrajectory answers those times from
// its table with the very values the wrapped path gives (bit for bit: they were computed by
// it at the same doubles), and every other time (the contour search's probes) from the wrapped
// path. So a run on it equals a run on the path itself, at a fraction of the path's cost when
// its evaluation is dear (trigonometry, splines).

#include "trajectory/trajectory.h"

#include <cstdint>
#include <vector>

namespace feedtune {

/// The time of sample k of a run with sample time `ts` [s]: the one definition the simulator
/// and the tables use, so that a table answers the simulator's times bit for bit.
inline double sample_instant(std::int64_t k, double ts) { return static_cast<double>(k) * ts; }
/// The midpoint of sample interval k, where the simulator evaluates disturbances [s].
inline double interval_midpoint(std::int64_t k, double ts) { return sample_instant(k, ts) + 0.5 * ts; }

class SampledTrajectory final : public Trajectory {
 public:
  /// Samples `path` at k Ts for k = 0..samples and at k Ts + Ts / 2 for k = 0..samples - 1.
  SampledTrajectory(TrajectoryPtr path, double sample_time_s, std::int64_t samples);

  /// Bytes the table of `samples` sample intervals takes (to bound a cache before building it).
  static double table_bytes(std::int64_t samples);

  std::string_view name() const override { return path_->name(); }
  double duration() const override { return path_->duration(); }
  PathSample evaluate(double t) const override;
  std::optional<PointToPointMove> move() const override { return path_->move(); }
  std::optional<CircleGeometry> circle() const override { return path_->circle(); }

 private:
  TrajectoryPtr path_;
  double ts_;
  std::int64_t samples_;
  std::vector<PathSample> at_;   ///< at k Ts, k = 0..samples
  std::vector<PathSample> mid_;  ///< at k Ts + Ts / 2, k = 0..samples - 1
};

}  // namespace feedtune
