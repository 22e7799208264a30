#include "sim/sensor.h"

#include <cmath>
#include <numbers>

namespace feedtune {

namespace {
double low_pass_alpha(double cutoff_hz, double ts) {
  return 1.0 - std::exp(-2.0 * std::numbers::pi * cutoff_hz * ts);
}
}  // namespace

SensorState::SensorState(const SensorModel& model, double sample_time, std::uint64_t seed,
                         const FeedDrive& nominal)
    : model_(model), sample_time_(sample_time), engine_(seed), nominal_(nominal) {
  alpha_v_ = low_pass_alpha(model.velocity_filter_hz, sample_time);
  alpha_a_ = low_pass_alpha(model.acceleration_filter_hz, sample_time);
  const double wo = 2.0 * std::numbers::pi * model.observer_bandwidth_hz;
  l1_ = 3.0 * wo;
  l2_ = 3.0 * wo * wo;
  l3_ = wo * wo * wo;
}

void SensorState::reset(int axes, const double* position) {
  for (int i = 0; i < axes; ++i) {
    const double q = position[i];
    const double res = model_.encoder_resolution_m;
    last_position_[i] = res > 0.0 ? res * std::round(q / res) : q;
    velocity_[i] = 0.0;
    acceleration_[i] = 0.0;
    q_hat_[i] = last_position_[i];
    v_hat_[i] = w_hat_[i] = force_[i] = 0.0;
  }
}

void SensorState::apply(int axis, double force) {
  force_[axis] = force;
  if (model_.kind != SensorKind::kObserver) return;
  // Predict the estimate at the next sample with the force held over the interval.
  const AxisParameters& p = nominal_.axes[static_cast<std::size_t>(axis)];
  const double acc = (force - friction_force(p, nominal_.friction, v_hat_[axis])) / p.mass + w_hat_[axis];
  q_hat_[axis] += sample_time_ * v_hat_[axis];
  v_hat_[axis] += sample_time_ * acc;
}

AxisMeasurement SensorState::measure(int axis, double position, double velocity,
                                     double acceleration) {
  if (model_.kind == SensorKind::kIdeal) return AxisMeasurement{position, velocity, acceleration};
  double q = position;
  if (model_.noise_std_m > 0.0) q += model_.noise_std_m * noise_(engine_);
  const double res = model_.encoder_resolution_m;
  if (res > 0.0) q = res * std::round(q / res);
  if (model_.kind == SensorKind::kObserver) {
    // Correct the prediction made over the last interval (see apply()) with the new encoder
    // reading and report the corrected estimate: the correction half of a forward-Euler step
    // of the continuous observer, the model half follows once the new force is known.
    const AxisParameters& p = nominal_.axes[static_cast<std::size_t>(axis)];
    const double ts = sample_time_;
    const double innovation = q - q_hat_[axis];
    q_hat_[axis] += ts * l1_ * innovation;
    v_hat_[axis] += ts * l2_ * innovation;
    w_hat_[axis] += ts * l3_ * innovation;
    const double model_acc =
        (force_[axis] - friction_force(p, nominal_.friction, v_hat_[axis])) / p.mass;
    const AxisMeasurement m{q, v_hat_[axis], model_acc + w_hat_[axis]};
    return m;
  }
  const double raw_velocity = (q - last_position_[axis]) / sample_time_;
  last_position_[axis] = q;
  const double previous_velocity = velocity_[axis];
  velocity_[axis] += alpha_v_ * (raw_velocity - velocity_[axis]);
  const double raw_acceleration = (velocity_[axis] - previous_velocity) / sample_time_;
  acceleration_[axis] += alpha_a_ * (raw_acceleration - acceleration_[axis]);
  return AxisMeasurement{q, velocity_[axis], acceleration_[axis]};
}

}  // namespace feedtune
