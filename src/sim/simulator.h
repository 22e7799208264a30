#pragma once
// The sampled-data closed-loop simulator (notes section 6).
//
// At each sample t_k = k Ts: the sensors measure the true state, the controller computes
// a command, the actuator clips it (and optionally delays it one sample), and the command is
// held (zero-order hold) while the plant is integrated over [t_k, t_k + Ts] with `substeps`
// fixed RK4 steps. Exogenous disturbances are evaluated at the interval midpoint and held
// across the sub-steps (second-order accurate in Ts); state-dependent disturbance terms are
// evaluated at every RK4 stage. Energy integrals are integrated as extra quadrature states
// of the same RK4 steps, so the energy balance closes to integrator accuracy.
//
// simulate() is a pure function of its arguments: the same inputs and seed give
// bit-identical results.

#include "controller/controller.h"
#include "disturbance/disturbance.h"
#include "metrics/metrics.h"
#include "plant/feed_drive.h"
#include "sim/sensor.h"
#include "trajectory/trajectory.h"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace feedtune {

struct ActuatorModel {
  double force_limit_n = std::numeric_limits<double>::infinity();  ///< |tau| <= limit [N]
  bool computation_delay = false;  ///< apply the command one sample after it is computed
};

/// A run stops early, with a status, when one of these is crossed.
struct AbortBounds {
  double max_tracking_error_m = 0.05;  ///< |q_ref - q| on any axis [m]
  double max_contour_error_m = std::numeric_limits<double>::infinity();  ///< |contour error| [m]
  double max_saturation_time_s = std::numeric_limits<double>::infinity();  ///< time clipped, any axis [s]
};

struct SimulationOptions {
  double duration_s = 0.0;       ///< 0: the trajectory's duration [s]
  double sample_time_s = 1e-4;   ///< Ts of the controller [s]
  int substeps = 4;              ///< RK4 steps per sample
  SensorModel sensor;
  ActuatorModel actuator;
  AbortBounds abort;
  MetricsOptions metrics;
  std::vector<double> initial_offset_m;  ///< q(0) - q_ref(0) per axis [m]; empty: all zero
  std::uint64_t seed = 1;        ///< sensor noise engine
  int log_every = 0;             ///< keep every n-th sample in the time series; 0: no log
};

/// kOutOfBounds: an AbortBounds limit was crossed (early abort; the reason names which).
enum class RunStatus { kCompleted, kDiverged, kOutOfBounds };
const char* to_string(RunStatus status);

/// Decimated time series of a run: named columns, row-major values.
struct TimeSeries {
  std::vector<std::string> columns;
  std::vector<double> values;
  int rows() const {
    return columns.empty() ? 0 : static_cast<int>(values.size() / columns.size());
  }
};

struct SimulationSummary {
  RunStatus status = RunStatus::kCompleted;
  std::string reason;       ///< why the run stopped early; empty when completed
  double end_time_s = 0.0;  ///< time reached [s]
  RunMetrics metrics;       ///< over the part of the run that was simulated
  TimeSeries log;
  double wall_time_s = 0.0; ///< timing only: excluded from determinism comparisons
};

/// Empty when the options fit the plant and controller, else the first problem found
/// (sample time, sub-steps, the smooth-friction stiffness against the sub-step, axes).
std::string validate(const SimulationOptions& options, const FeedDrive& truth,
                     const Controller& controller, const Trajectory& trajectory);

/// Runs one closed loop. `truth` is the simulated machine (the controller holds the nominal
/// one). Throws std::invalid_argument when validate() reports a problem; a divergent or
/// out-of-bounds run is a result (status and reason), not an exception.
SimulationSummary simulate(const FeedDrive& truth, const DisturbanceSet& disturbances,
                           const Trajectory& trajectory, const Controller& controller,
                           const SimulationOptions& options);

}  // namespace feedtune
