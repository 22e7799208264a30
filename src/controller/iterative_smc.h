#pragma once
// Paper 001's sliding-mode controllers (Bristow-style learning around them is the engine's,
// sim/learning.h), per channel with the paper's sign e = y - y_ref:
//
//     s = unit (lambda e + e'),   u = -Gamma sigm_a(s),   sigm_a(s) = tanh(a s / 2),
//     force = Ku u                                  (Ku: the channel motor's force constant)
//   gismc (C1), global iterative SMC:   Gamma' = Gamma_bar |s|
//   modified_adaptive_smc (C2):         Gamma' = Gamma_bar |s| sgn(|s| - eps)
//   smc_learning (C3), traditional SMC: Gamma = Gamma(0) fixed
//
// s is formed in `length_unit` (1 = metres; the paper's gains behave as intended with
// millimetres, 1e3). y and e' are the measured position and velocity against the reference
// the controller is given (with the learned offset when the scenario learns). Gamma starts
// at Gamma(0) and takes one forward-Euler step per sample; it is frozen while the command
// exceeds the actuator's limit (anti-windup) and kept >= 0. u is in the motor's command
// unit (V for the gantry's amplifiers, A for the feed drive's).
//
// Gains: lambda [1/s], a [1/(unit/s)], gamma_initial [command], length_unit [1/m], and
// gamma_bar [command/unit] (C1, C2), epsilon [unit/s] (C2). State: Gamma. Signals: s, Gamma.

#include "controller/controller.h"

namespace feedtune {

class IterativeSmc final : public Controller {
 public:
  enum class Variant { kGlobalIterative, kModifiedAdaptive, kTraditional };

  IterativeSmc(Variant variant, GainVector gains, FeedDrive nominal, double sample_time);
  static std::vector<GainSpec> gain_specs(Variant variant);

  Variant variant() const { return variant_; }
  std::vector<std::string> state_names() const override { return {"gamma"}; }
  std::vector<std::string> signal_names() const override { return {"sliding", "gamma"}; }
  void initialize(ControllerState& state, const ControllerInput& input) const override;
  void compute(ControllerState& state, const ControllerInput& input,
               std::span<double> force) const override;

 private:
  Variant variant_;
  double lambda_, a_, gamma_initial_, unit_, gamma_bar_, epsilon_;
};

}  // namespace feedtune
