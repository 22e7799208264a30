#pragma once
// Learning trials: a scenario may run its closed loop N times from rest, learning a reference
// offset from one trial to the next (iterative learning control on the reference, Bristow,
// Tharayil and Alleyne 2006), around any controller that follows a reference.
//
// Per channel, with r the channel's reference and y_k the positions its sensor measured in
// trial k (samples 0..n), the next trial's reference is r + w_{k+1}:
//   standard (default):  w_{k+1} = Q[w_k + gamma shift_delta(r - y_k)]
//     shift_delta a phase lead of `lead_samples` samples (the last samples repeat the end),
//     Q a zero-phase (forward-backward) second-order Butterworth low-pass at q_cutoff_hz;
//   as_published (paper 001 as printed): w_{k+1} = w_k + gamma (r + w_k - y_k),
//     the error against the modified reference, no lead, no filter.
// The offset's rate and acceleration (central differences) join the reference's, so
// feedforward controllers see a consistent reference. Every trial starts from rest with the
// controller's state initialised afresh; trial k (1-based) draws its sensor noise from the
// seed mix_trial_seed(seed, k).

#include "sim/simulator.h"

#include <cstdint>
#include <vector>

namespace feedtune {

struct LearningOptions {
  enum class Law { kStandard, kAsPublished };
  Law law = Law::kStandard;
  double gain = 1.0;          ///< gamma (the paper's l)
  int lead_samples = 20;      ///< delta: phase lead [samples]
  double q_cutoff_hz = 40.0;  ///< Q filter cutoff [Hz]
};

/// How a scenario's runs repeat.
struct TrialPlan {
  int trials = 1;
  LearningOptions learning;
  /// The trial whose time series is logged, 1-based; 0: the last. If the runs end earlier
  /// (a trial diverged or left its bounds), the last trial run is logged.
  int log_trial = 0;
};

/// How the metrics of a scenario's trials fold into one figure (the tuner's choice).
enum class TrialAggregation { kLast, kMean, kWorst };
const char* to_string(TrialAggregation aggregation);

/// Every trial of one controller. The headline is the last trial run.
struct TrialRuns {
  std::vector<SimulationSummary> trials;  ///< in order; only the logged one keeps its log
  int logged_trial = 0;                   ///< 1-based; 0 without a log
  const SimulationSummary& last() const { return trials.back(); }
};

/// The noise seed of trial `trial` (1-based): `seed` itself for the first.
std::uint64_t mix_trial_seed(std::uint64_t seed, int trial);

/// Runs plan.trials trials of `controller` on `truth`, learning between them when `learn`.
/// Stops after a trial that did not complete (diverged, out of bounds, interrupted): that
/// trial is the last. Throws std::invalid_argument as simulate() does, or for a plan with
/// trials < 1, log_trial outside [0, trials], or learning options out of range.
TrialRuns run_trials(const Plant& truth, const DisturbanceSet& disturbances,
                     const Trajectory& trajectory, const Controller& controller,
                     const SimulationOptions& options, const TrialPlan& plan, bool learn);

/// Empty when the plan is usable, else the first problem.
std::string validate(const TrialPlan& plan, double sample_time_s);

/// One learning step on a sampled channel signal: the next trial's reference offset from
/// this trial's offset, the channel's reference and its measured positions (see above).
std::vector<double> learning_update(const std::vector<double>& learned,
                                    const std::vector<double>& reference,
                                    const std::vector<double>& measured,
                                    const LearningOptions& options, double sample_time_s);


}  // namespace feedtune
