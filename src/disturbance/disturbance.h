#pragma once
// Disturbance sets: named, combinable forces acting on the channels (scenarios/README.md,
// "disturbances").
//
// A DisturbanceSet is a const description: evaluate() is a pure function of time, axis and
// reference. Random components draw their tones once, at construction, from their seed.
// Each component acts on a chosen subset of axes; the set sums its components.

#include "core/signals.h"
#include "plant/feed_drive.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace feedtune {

/// One additive disturbance term.
class DisturbanceComponent {
 public:
  virtual ~DisturbanceComponent() = default;
  virtual std::string kind() const = 0;
  /// The disturbance on `axis` at time t [s] given that axis's reference.
  virtual AxisDisturbance evaluate(double t, const AxisReference& reference) const = 0;
};

/// d = force.
class ConstantDisturbance final : public DisturbanceComponent {
 public:
  explicit ConstantDisturbance(double force_n) : force_(force_n) {}
  std::string kind() const override { return "constant"; }
  AxisDisturbance evaluate(double, const AxisReference&) const override;

 private:
  double force_;
};

/// Paper 000's rho = c0 + c_q q + c_v q' + c_a q'' [N].
/// kReference (our default reading of paper 000, results/paper000_reproduction.md): evaluated on the reference signals, an
///   exogenous force opposing the motion.
/// kState (literal reading): evaluated on the true plant state; the c_a term adds c_a kg
///   of effective mass.
class Paper000Disturbance final : public DisturbanceComponent {
 public:
  enum class Form { kReference, kState };
  struct Coefficients {
    double constant_n = 300.0;   ///< c0 [N]
    double position_n_per_m = 100.0;   ///< c_q [N/m]
    double velocity_n_s_per_m = 100.0; ///< c_v [N s/m]
    double acceleration_kg = 100.0;    ///< c_a [kg]
  };
  Paper000Disturbance(Form form, Coefficients c) : form_(form), c_(c) {}
  std::string kind() const override { return "paper000"; }
  AxisDisturbance evaluate(double, const AxisReference& reference) const override;

 private:
  Form form_;
  Coefficients c_;
};

/// d = amplitude sin(2 pi f t + phase).
class SinusoidalDisturbance final : public DisturbanceComponent {
 public:
  SinusoidalDisturbance(double amplitude_n, double frequency_hz, double phase_rad)
      : amplitude_(amplitude_n), frequency_(frequency_hz), phase_(phase_rad) {}
  std::string kind() const override { return "sinusoid"; }
  AxisDisturbance evaluate(double t, const AxisReference&) const override;

 private:
  double amplitude_, frequency_, phase_;
};

/// d = force for t >= time, 0 before.
class StepDisturbance final : public DisturbanceComponent {
 public:
  StepDisturbance(double force_n, double time_s) : force_(force_n), time_(time_s) {}
  std::string kind() const override { return "step"; }
  AxisDisturbance evaluate(double t, const AxisReference&) const override;

 private:
  double force_, time_;
};

/// Band-limited random force: a sum of `tones` sinusoids at frequencies spread evenly over
/// [f_min, f_max] with random phases drawn from `seed` (std::mt19937_64), scaled so that the
/// RMS over a long run is `rms`. A pure function of time: replaying a seed replays the force,
/// and its spectrum is exactly confined to the band.
///
/// How it is evaluated: the tones are evenly spaced, w_k = w_0 + k dw, so
///   sum_k sin(w_k t + p_k) = Im( e^{i w_0 t} sum_k c_k z^k ),  c_k = e^{i p_k}, z = e^{i dw t},
/// a polynomial in the unit phasor z (two sincos and one complex multiply-add per tone instead
/// of one sin per tone: the simulator asks for it twice per sample, once per axis, and with 64
/// tones the sines were most of a realistic run's cost). The polynomial is split into four
/// interleaved Horner chains in z^4 so that they overlap in the pipeline. Its rounding error
/// grows like k ulps of dw t; the direct sum's is an ulp of w_k t for each tone: the two agree
/// with a long-double sum to the same order (test: RandomDisturbance.*).
class RandomDisturbance final : public DisturbanceComponent {
 public:
  RandomDisturbance(double rms_n, double f_min_hz, double f_max_hz, int tones, std::uint64_t seed);
  std::string kind() const override { return "random"; }
  AxisDisturbance evaluate(double t, const AxisReference&) const override;

  /// The same sum evaluated tone by tone, sin(w_k t + p_k) (the definition; for tests).
  double direct_sum(double t) const;

 private:
  static constexpr std::size_t kChains = 4;
  double tone_amplitude_;
  double omega_0_ = 0.0, delta_omega_ = 0.0;  ///< w_0 and dw [rad/s]
  std::vector<double> phase_;                 ///< p_k
  /// c_k = e^{i p_k} in chain order: chain r holds k = r, r + 4, r + 8, ... (zero-padded to a
  /// whole number of rows of kChains), real and imaginary parts apart.
  std::vector<double> coefficient_re_, coefficient_im_;
};

/// The disturbances of a scenario: components, each on a subset of axes.
class DisturbanceSet {
 public:
  /// Adds `component` acting on the listed axes (empty list: every axis).
  void add(std::shared_ptr<const DisturbanceComponent> component, std::vector<int> axes);
  /// Sum of every component acting on `axis`.
  AxisDisturbance evaluate(double t, int axis, const AxisReference& reference) const;
  bool empty() const { return entries_.empty(); }

 private:
  struct Entry {
    std::shared_ptr<const DisturbanceComponent> component;
    std::vector<int> axes;
  };
  std::vector<Entry> entries_;
};

}  // namespace feedtune
