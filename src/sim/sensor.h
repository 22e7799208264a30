#pragma once
// Sensor models: what the controller measures of each axis at a sample instant.

#include "core/signals.h"
#include "plant/feed_drive.h"

#include <cstdint>
#include <random>

namespace feedtune {

/// kIdeal: the controller sees the true position, velocity and acceleration. The true
///   acceleration is the plant's q'' at t_k- (with the force held over the previous
///   interval): what a perfect accelerometer reads just before the update.
/// kRealistic: an encoder. Position = quantise(q + noise) with round-to-nearest count;
///   velocity = backward difference of positions through a first-order low-pass at
///   velocity_filter_hz; acceleration = backward difference of that filtered velocity through
///   a second first-order low-pass at acceleration_filter_hz. Each low-pass is the exact
///   discretisation y += (1 - exp(-2 pi fc Ts)) (x - y). Filters start at rest.
/// kObserver: the same encoder, with velocity and acceleration from a model-based observer
///   (a disturbance observer) instead of differences. It runs the nominal axis model
///     q' = v,  v' = (tau - c0 v - L0 f(v)) / m0 + w,  w' = 0
///   on the applied force, corrected by the encoder with gains that put all three observer
///   poles at -observer_bandwidth (l1 = 3 wo, l2 = 3 wo^2, l3 = wo^3), stepped by forward Euler
///   at the sample rate. The acceleration estimate is (tau - c0 v^ - L0 f(v^)) / m0 + w^: the
///   lumped disturbance w^ is what gives sliding-mode controllers their e''.
enum class SensorKind { kIdeal, kRealistic, kObserver };

struct SensorModel {
  SensorKind kind = SensorKind::kIdeal;
  double encoder_resolution_m = 0.5e-6;    ///< one count [m]; 0 disables quantisation
  double noise_std_m = 0.0;                ///< white position noise before quantisation [m]
  double velocity_filter_hz = 2000.0;      ///< [Hz]
  double acceleration_filter_hz = 300.0;   ///< [Hz]
  double observer_bandwidth_hz = 500.0;    ///< wo / (2 pi) of kObserver [Hz]
};

/// Per-run sensor state of all axes (filters and the noise engine).
class SensorState {
 public:
  /// seed: the run's seed, so a noisy run replays exactly. `nominal`: the model the
  /// observer runs (the controller's nominal plant).
  SensorState(const SensorModel& model, double sample_time, std::uint64_t seed, const FeedDrive& nominal);
  /// Called once with the initial true positions before the first sample.
  void reset(int axes, const double* position);
  /// The measurement of `axis` from its true signals.
  AxisMeasurement measure(int axis, double position, double velocity, double acceleration);
  /// Tells the observer the force applied over the coming sample interval [N].
  void apply(int axis, double force);

 private:
  SensorModel model_;
  double sample_time_;
  double alpha_v_ = 1.0, alpha_a_ = 1.0;
  std::mt19937_64 engine_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  double last_position_[kMaxAxes] = {};
  double velocity_[kMaxAxes] = {};
  double acceleration_[kMaxAxes] = {};
  // Observer: estimates and the force held over the current interval.
  FeedDrive nominal_;
  double l1_ = 0.0, l2_ = 0.0, l3_ = 0.0;
  double q_hat_[kMaxAxes] = {}, v_hat_[kMaxAxes] = {}, w_hat_[kMaxAxes] = {}, force_[kMaxAxes] = {};
};

}  // namespace feedtune
