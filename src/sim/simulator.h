#pragma once
// The sampled-data closed-loop simulator: one engine for every plant (plant/plant.h).
//
// At each sample t_k = k Ts: the sensors measure the true channel positions, the controller
// computes a command per channel, the actuator clips it (and optionally delays it one
// sample), and the command is held (zero-order hold) while the plant is integrated over
// [t_k, t_k + Ts] with `substeps` fixed RK4 steps (Plant::advance). Exogenous disturbances are evaluated at the interval midpoint and held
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
#include "plant/plant.h"
#include "sim/run_size.h"
#include "sim/sensor.h"
#include "trajectory/trajectory.h"

#include <array>
#include <atomic>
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

/// Progress and cancellation of a long run, shared with the caller (and between threads).
/// Both are looked at every kMonitorStride samples, never in between: with both null (the
/// default) a run does no extra work. Neither changes the result of a run that finishes.
struct RunMonitor {
  std::atomic<std::int64_t>* samples_done = nullptr;  ///< advanced by the samples simulated
  const std::atomic<bool>* cancel = nullptr;          ///< set: the run stops, `interrupted`
};
inline constexpr std::int64_t kMonitorStride = 4096;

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
  /// Added to a channel's computed command at every sample k, before the delay and the limit
  /// [N] (the frequency response's excitation, analysis/frequency_response.h); at least one
  /// value per sample (0..n). Null: nothing added.
  std::array<const std::vector<double>*, kMaxAxes> command_excitation{};
  int log_every = 0;             ///< keep every n-th sample in the time series; 0: no log
  /// Bound of the memory the run keeps in proportion to its length [bytes] (run_footprint()).
  double memory_limit_bytes = kDefaultMemoryLimitBytes;
  RunMonitor monitor;
};

/// kOutOfBounds: an AbortBounds limit was crossed (early abort; the reason names which).
enum class RunStatus { kCompleted, kDiverged, kOutOfBounds };
const char* to_string(RunStatus status);

/// Decimated time series of a run: named columns, row-major values. Columns: t; per channel
/// ref_ (the path's reference, without a learned offset), pos_ (true position), meas_ (what
/// the position sensor reported: the encoder reading), vel_ (true velocity), force_ (applied
/// over the coming interval), command_ (before the actuator's limit); contour_error; the
/// controller's signals per channel; the plant's state (Plant::state_names()).
struct TimeSeries {
  std::vector<std::string> columns;
  std::vector<double> values;
  std::int64_t rows() const {
    return columns.empty() ? 0 : static_cast<std::int64_t>(values.size() / columns.size());
  }
};

struct SimulationSummary {
  RunStatus status = RunStatus::kCompleted;
  std::string reason;       ///< why the run stopped early; empty when completed
  double end_time_s = 0.0;  ///< time reached [s]
  RunMetrics metrics;       ///< over the part of the run that was simulated
  TimeSeries log;
  double wall_time_s = 0.0; ///< timing only: excluded from determinism comparisons
  /// Stopped by RunMonitor::cancel: a partial run, not a result to report.
  bool interrupted = false;
};

/// What a run of simulate() keeps in proportion to its length: the buffers it reserves
/// before the first sample (MetricsRecorder's per-sample errors and times, the log).
struct RunFootprint {
  double samples = 0.0;        ///< sample intervals round(duration / Ts), as a double
  double metrics_bytes = 0.0;  ///< (samples + 1) x (2 axes + 1 + contour + circle) x 8 [bytes]
  double log_rows = 0.0;       ///< samples / log_every + 2 (0 without a log)
  double log_columns = 0.0;    ///< t, 6 per channel, contour error, signals per channel, state
  double log_bytes() const { return log_rows * log_columns * kBytesPerValue; }
  double bytes() const { return metrics_bytes + log_bytes(); }
};
/// Computed in doubles, so any duration and sample time give a finite estimate.
RunFootprint run_footprint(const SimulationOptions& options, const Trajectory& trajectory, int axes,
                           int controller_signals, int plant_states = 0);

/// The size rules of one run (sample time, sample count, memory_limit_bytes) for a run that
/// keeps `footprint` (see run_size.h).
SizeCheck check_run_size(const SimulationOptions& options, const Trajectory& trajectory,
                         const RunFootprint& footprint);

/// Empty when the options fit the plant and controller, else the first problem found
/// (sample time, sub-steps, the run's size (check_run_size), the plant's own rules against
/// the sub-step (Plant::validate), channels).
std::string validate(const SimulationOptions& options, const Plant& truth,
                     const Controller& controller, const Trajectory& trajectory);

/// Learning across trials (sim/learning.h) reaches into a run through these: an offset added
/// to each channel's reference at every sample, and the positions the channel sensors
/// measured at every sample, written by the run. Per channel, samples 0..n; null: none.
struct ReferenceLearning {
  std::array<const std::vector<double>*, kMaxAxes> offset{};
  std::array<std::vector<double>*, kMaxAxes> measured{};
};

/// Runs one closed loop. `truth` is the simulated machine (the controller holds the nominal
/// channel models). Throws std::invalid_argument when validate() reports a problem; a
/// divergent or out-of-bounds run is a result (status and reason), not an exception.
SimulationSummary simulate(const Plant& truth, const DisturbanceSet& disturbances,
                           const Trajectory& trajectory, const Controller& controller,
                           const SimulationOptions& options,
                           const ReferenceLearning* learning = nullptr);

/// The same on a feed drive.
SimulationSummary simulate(const FeedDrive& truth, const DisturbanceSet& disturbances,
                           const Trajectory& trajectory, const Controller& controller,
                           const SimulationOptions& options);
std::string validate(const SimulationOptions& options, const FeedDrive& truth,
                     const Controller& controller, const Trajectory& trajectory);

}  // namespace feedtune
