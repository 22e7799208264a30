#include "sim/sensor.h"

#include <cmath>
#include <numbers>

namespace feedtune {

namespace {
double low_pass_alpha(double cutoff_hz, double ts) {
  return 1.0 - std::exp(-2.0 * std::numbers::pi * cutoff_hz * ts);
}
}  // namespace

SensorState::SensorState(const SensorModel& model, double sample_time, std::uint64_t seed)
    : model_(model), sample_time_(sample_time), engine_(seed) {
  alpha_v_ = low_pass_alpha(model.velocity_filter_hz, sample_time);
  alpha_a_ = low_pass_alpha(model.acceleration_filter_hz, sample_time);
}

void SensorState::reset(int axes, const double* position) {
  for (int i = 0; i < axes; ++i) {
    const double q = position[i];
    const double res = model_.encoder_resolution_m;
    last_position_[i] = res > 0.0 ? res * std::round(q / res) : q;
    velocity_[i] = 0.0;
    acceleration_[i] = 0.0;
  }
}

AxisMeasurement SensorState::measure(int axis, double position, double velocity,
                                     double acceleration) {
  if (model_.kind == SensorKind::kIdeal) return AxisMeasurement{position, velocity, acceleration};
  double q = position;
  if (model_.noise_std_m > 0.0) q += model_.noise_std_m * noise_(engine_);
  const double res = model_.encoder_resolution_m;
  if (res > 0.0) q = res * std::round(q / res);
  const double raw_velocity = (q - last_position_[axis]) / sample_time_;
  last_position_[axis] = q;
  const double previous_velocity = velocity_[axis];
  velocity_[axis] += alpha_v_ * (raw_velocity - velocity_[axis]);
  const double raw_acceleration = (velocity_[axis] - previous_velocity) / sample_time_;
  acceleration_[axis] += alpha_a_ * (raw_acceleration - acceleration_[axis]);
  return AxisMeasurement{q, velocity_[axis], acceleration_[axis]};
}

}  // namespace feedtune
