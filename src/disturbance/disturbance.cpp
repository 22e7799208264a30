#include "disturbance/disturbance.h"

#include <algorithm>
#include <array>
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
  omega_0_ = 2.0 * std::numbers::pi * f_min_hz;
  delta_omega_ = tones == 1 ? 0.0 : 2.0 * std::numbers::pi * (f_max_hz - f_min_hz) / (tones - 1);
  std::mt19937_64 engine(seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
  phase_.resize(static_cast<std::size_t>(tones));
  for (double& p : phase_) p = phase(engine);
  // Rows of kChains coefficients: entry (row j, chain r) is tone k = kChains j + r.
  const std::size_t rows = (phase_.size() + kChains - 1) / kChains;
  coefficient_re_.assign(rows * kChains, 0.0);
  coefficient_im_.assign(rows * kChains, 0.0);
  for (std::size_t k = 0; k < phase_.size(); ++k) {
    coefficient_re_[k] = std::cos(phase_[k]);
    coefficient_im_[k] = std::sin(phase_[k]);
  }
}

double RandomDisturbance::direct_sum(double t) const {
  double sum = 0.0;
  for (std::size_t k = 0; k < phase_.size(); ++k) {
    sum += std::sin((omega_0_ + static_cast<double>(k) * delta_omega_) * t + phase_[k]);
  }
  return sum;
}

AxisDisturbance RandomDisturbance::evaluate(double t, const AxisReference&) const {
  // z = e^{i dw t} and w = z^kChains (two squarings).
  const double zr = std::cos(delta_omega_ * t), zi = std::sin(delta_omega_ * t);
  double wr = zr * zr - zi * zi, wi = 2.0 * zr * zi;
  const double w2r = wr * wr - wi * wi, w2i = 2.0 * wr * wi;
  wr = w2r;
  wi = w2i;
  // Horner in w, one chain per residue r of k mod kChains, from the highest row down.
  std::array<double, kChains> ar{}, ai{};
  const std::size_t rows = coefficient_re_.size() / kChains;
  for (std::size_t j = rows; j-- > 0;) {
    const double* cr = coefficient_re_.data() + j * kChains;
    const double* ci = coefficient_im_.data() + j * kChains;
    for (std::size_t r = 0; r < kChains; ++r) {
      const double re = ar[r] * wr - ai[r] * wi + cr[r];
      ai[r] = ar[r] * wi + ai[r] * wr + ci[r];
      ar[r] = re;
    }
  }
  // S = a_0 + z (a_1 + z (a_2 + z a_3)).
  double sr = ar[kChains - 1], si = ai[kChains - 1];
  for (std::size_t r = kChains - 1; r-- > 0;) {
    const double re = sr * zr - si * zi + ar[r];
    si = sr * zi + si * zr + ai[r];
    sr = re;
  }
  // Im(e^{i w_0 t} S).
  const double br = std::cos(omega_0_ * t), bi = std::sin(omega_0_ * t);
  return AxisDisturbance{tone_amplitude_ * (br * si + bi * sr), 0.0, 0.0, 0.0};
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
