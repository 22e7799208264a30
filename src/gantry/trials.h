#pragma once
// Paper 001's controllers on the gantry, run over repeated trials with iterative learning.
//
// Per carriage n in {x1, x2, y} (notes section 2; the paper's sign e = y - y_ref):
//     s = lambda e + e',   u = -Gamma sigm_a(s),   sigm_a(s) = tanh(a s / 2)     [V]
//   C1 global iterative SMC:   Gamma' = Gamma_bar |s|              + learning
//   C2 modified adaptive SMC:  Gamma' = Gamma_bar |s| sgn(|s| - eps)  (no learning)
//   C3 traditional SMC:        Gamma = Gamma(0) fixed              + learning
// s is formed in `length_unit` (1 = metres; the paper's gains behave as intended with
// millimetres, 1e3): s = unit (lambda e + e'). Gamma is frozen while the command saturates
// (anti-windup) and kept >= 0. Each trial starts from rest with Gamma = Gamma(0).
//
// Learning on the reference (Bristow, Tharayil, Alleyne 2006):
//   r_{k+1} = r + w_{k+1},  w_{k+1} = Q[w_k + gamma shift_delta(r - y_k)]
// with y_k the measured carriage positions of trial k, shift_delta a phase lead of `lead`
// samples and Q a zero-phase (forward-backward) second-order Butterworth low-pass. The paper's
// printed law w_{k+1} = w_k + l (r_k - y_k), with the error against the modified reference
// r_k and no filter, is the `as_published` option.

#include "core/gain_vector.h"
#include "gantry/gantry_plant.h"
#include "sim/simulator.h"
#include "trajectory/trajectory.h"

#include <cstdint>
#include <string>
#include <vector>

namespace feedtune {

enum class GantryControllerType { kGlobalIterative, kModifiedAdaptive, kTraditionalLearning };

/// "gismc" (C1), "modified_adaptive_smc" (C2), "smc_learning" (C3).
std::vector<std::string> gantry_controller_types();
GantryControllerType gantry_controller_type(const std::string& name);
const char* to_string(GantryControllerType type);
bool uses_learning(GantryControllerType type);
/// lambda, a, gamma_initial, gamma_bar, epsilon (C2's band), length_unit.
std::vector<GainSpec> gantry_gain_specs(GantryControllerType type);

struct LearningOptions {
  enum class Law { kStandard, kAsPublished };
  Law law = Law::kStandard;
  double gain = 1.0;             ///< gamma (or the paper's l)
  int lead_samples = 20;         ///< delta: phase lead [samples]
  double q_cutoff_hz = 40.0;     ///< Q filter cutoff [Hz]
};

/// Carriage encoders: y = quantise(x + noise), round to the nearest count; white Gaussian noise
/// from an engine seeded with TrialOptions::seed (continuing from trial to trial).
struct GantrySensor {
  double encoder_resolution_m = 0.5e-6;
  double noise_std_m = 0.0;            ///< white position noise before quantisation [m]
  double velocity_filter_hz = 1000.0;  ///< first-order low-pass on the differenced position
};

struct TrialOptions {
  double sample_time_s = 5e-5;  ///< Ts [s] (paper 001 ran at 20 kHz)
  int substeps = 2;             ///< RK4 steps per sample
  int trials = 6;
  double duration_s = 0.0;      ///< 0: the trajectory's duration
  GantrySensor sensor;
  GantryActuators actuators;
  LearningOptions learning;
  std::uint64_t seed = 1;  ///< encoder noise engine
  /// > 0: record one trial's time series (GantryRun::log), every n-th sample and the last.
  int log_every = 0;
  /// The trial to record, 1-based; 0: the last. If the run ends earlier (a trial diverged),
  /// the last trial run is recorded.
  int log_trial = 0;
  /// Bound of the memory the runs keep in proportion to the trial length [bytes]
  /// (check_trials_size()).
  double memory_limit_bytes = kDefaultMemoryLimitBytes;
  /// Progress (samples of every trial) and cancellation, as for the simulator.
  RunMonitor monitor;
};

/// Columns of GantryRun::log, one row per recorded sample t_k: t [s]; per carriage x1, x2, y:
/// ref_* (the path's carriage reference, without the learned offset) [m], pos_* (the encoder
/// reading the controller used) [m], force_* (the motor force applied over [t_k, t_k+1)) [N],
/// command_* (the command before the actuator's limits) [V]; then the true state q_X [m],
/// q_Theta [rad], q_Y [m] and qd_X [m/s], qd_Theta [rad/s], qd_Y [m/s]. The last row
/// (t = duration) repeats the last force and command.
std::vector<std::string> gantry_log_columns();

/// Metrics of one trial (paper 001 Tables II-V, plus contour error and energy).
struct TrialMetrics {
  double rms_error_m[3] = {};        ///< per carriage x1, x2, y against the original reference
  double max_error_m[3] = {};
  double rms_sliding[3] = {};        ///< s in the controller's length unit per second
  double max_sliding[3] = {};
  double rms_contour_error_m = 0.0;  ///< end effector against the path (exact, local)
  double max_contour_error_m = 0.0;
  double energy_mechanical_j = 0.0;  ///< integral of sum F_i x_i' dt
  double command_energy_v2s = 0.0;   ///< integral of sum u_i^2 dt
  double saturation_time_s = 0.0;    ///< any command at its limit
  double final_gamma[3] = {};
  bool finite = true;                ///< false if the trial diverged (then it stopped early)
};

struct GantryRun {
  std::string controller;
  GantryControllerType type;
  std::vector<TrialMetrics> trials;
  TimeSeries log;        ///< with TrialOptions::log_every > 0 (gantry_log_columns)
  int logged_trial = 0;  ///< 1-based trial in `log`; 0 without a log
  /// Stopped by TrialOptions::monitor.cancel: partial, not a result to report.
  bool interrupted = false;
};

/// Empty when the options can run on the path, else the first problem found (sample time,
/// sub-steps, trials, logging, noise, and the size of one controller's run).
std::string validate(const TrialOptions& options, const Trajectory& path);

/// The size rules (run_size.h) for `controllers` runs of run_gantry_trials, `concurrent` of
/// them at once. Each run keeps, for the carriages x1, x2, y, the reference, its rate, the
/// learned offset and the measured positions at every sample, and one more signal while
/// learning (13 values a sample); every run's log is kept until all are written, with the CSV
/// text of one. The trials of a run reuse its buffers, so their number does not count.
SizeCheck check_trials_size(const TrialOptions& options, const Trajectory& path, int controllers,
                            int concurrent);

/// Sample instants of one run (every trial) of run_gantry_trials, for progress lines.
std::int64_t gantry_run_samples(const TrialOptions& options, const Trajectory& path);

/// Runs `options.trials` trials of one controller on the path (the end effector follows
/// trajectory; carriages x1 = x2 = x_ref, y = y_ref). Learning carries over between trials
/// for C1 and C3. Throws std::invalid_argument for unusable options (validate()).
GantryRun run_gantry_trials(const GantryParameters& plant, const Trajectory& path, const std::string& name,
                            GantryControllerType type, const GainVector& gains, const TrialOptions& options);

/// One learning step on a sampled carriage signal: the next trial's reference offset from
/// this trial's offset, original reference and measured positions (see the file comment).
std::vector<double> learning_update(const std::vector<double>& learned, const std::vector<double>& reference,
                                    const std::vector<double>& measured, const LearningOptions& options,
                                    double sample_time_s);

/// Zero-phase second-order Butterworth low-pass (forward then backward), in place.
void zero_phase_lowpass(std::vector<double>& signal, double cutoff_hz, double sample_time_s);

}  // namespace feedtune
