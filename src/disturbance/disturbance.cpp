#include "disturbance/disturbance.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <utility>

namespace feedtune {

AxisDisturbance ConstantDisturbance::evaluate(double, const AxisReference&) const {
  return AxisDisturbance{force_, 0.0, 0.0, 0.0};
}

AxisDisturbance Paper000Disturbance::evaluate(double, const AxisReference& r) const {
  if (form_ == Form::kState) {
    return AxisDisturbance{c_.constant_n, c_.position_n_per_m, c_.velocity_n_s_per_m,
                           c_.acceleration_kg};
  }
  const double force = c_.constant_n + c_.position_n_per_m * r.position +
                       c_.velocity_n_s_per_m * r.velocity + c_.acceleration_kg * r.acceleration;
  return AxisDisturbance{force, 0.0, 0.0, 0.0};
}

AxisDisturbance SinusoidalDisturbance::evaluate(double t, const AxisReference&) const {
  return AxisDisturbance{amplitude_ * std::sin(2.0 * std::numbers::pi * frequency_ * t + phase_),
                         0.0, 0.0, 0.0};
}

AxisDisturbance StepDisturbance::evaluate(double t, const AxisReference&) const {
  return AxisDisturbance{t >= time_ ? force_ : 0.0, 0.0, 0.0, 0.0};
}

RandomDisturbance::RandomDisturbance(double rms_n, double f_min_hz, double f_max_hz, int tones,
                                     std::uint64_t seed) {
  if (tones < 1 || !(f_min_hz > 0.0) || !(f_max_hz >= f_min_hz) || !(rms_n >= 0.0)) {
    throw std::invalid_argument("RandomDisturbance: need tones >= 1, 0 < f_min <= f_max, rms >= 0");
  }
  // Each tone of amplitude A has mean square A^2/2; N tones: rms^2 = N A^2 / 2.
  tone_amplitude_ = rms_n * std::sqrt(2.0 / tones);
  std::mt19937_64 engine(seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
  omega_.resize(static_cast<std::size_t>(tones));
  phase_.resize(static_cast<std::size_t>(tones));
  for (int k = 0; k < tones; ++k) {
    const double fraction = tones == 1 ? 0.0 : static_cast<double>(k) / (tones - 1);
    omega_[static_cast<std::size_t>(k)] = 2.0 * std::numbers::pi * (f_min_hz + fraction * (f_max_hz - f_min_hz));
    phase_[static_cast<std::size_t>(k)] = phase(engine);
  }
}

AxisDisturbance RandomDisturbance::evaluate(double t, const AxisReference&) const {
  double sum = 0.0;
  for (std::size_t k = 0; k < omega_.size(); ++k) sum += std::sin(omega_[k] * t + phase_[k]);
  return AxisDisturbance{tone_amplitude_ * sum, 0.0, 0.0, 0.0};
}

void DisturbanceSet::add(std::shared_ptr<const DisturbanceComponent> component, std::vector<int> axes) {
  entries_.push_back(Entry{std::move(component), std::move(axes)});
}

AxisDisturbance DisturbanceSet::evaluate(double t, int axis, const AxisReference& reference) const {
  AxisDisturbance total;
  for (const Entry& e : entries_) {
    if (!e.axes.empty() && std::find(e.axes.begin(), e.axes.end(), axis) == e.axes.end()) continue;
    const AxisDisturbance d = e.component->evaluate(t, reference);
    total.exogenous += d.exogenous;
    total.k_q += d.k_q;
    total.k_v += d.k_v;
    total.k_a += d.k_a;
  }
  return total;
}

}  // namespace feedtune
