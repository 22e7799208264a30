#pragma once
// Industrial baselines: PD with model feedforward, and PID with anti-windup.

#include "controller/controller.h"

namespace feedtune {

/// PD with model feedforward (the industry standard paper 000 describes), per axis:
///
///     e = q_ref - q,   tau = m0 q_ref'' + c0 q_ref' + L0 f(q_ref') + kp e + kd e'
///
/// with the nominal parameters (m0, c0, L0) and the plant's friction shape f. The
/// feedforward uses the reference only, so on the exact nominal plant the tracking error
/// is driven by initial error and disturbance alone; a constant disturbance d leaves the
/// steady error e = d / kp.
///
/// Gains: kp [N/m] stiffness, kd [N s/m] damping. No states.
class PdFeedforwardController final : public Controller {
 public:
  PdFeedforwardController(GainVector gains, FeedDrive nominal, double sample_time);
  static std::vector<GainSpec> gain_specs();

  std::vector<std::string> state_names() const override { return {}; }
  std::vector<std::string> signal_names() const override { return {}; }
  void initialize(ControllerState&, const ControllerInput&) const override {}
  void compute(ControllerState& state, const ControllerInput& input,
               std::span<double> force) const override;

 private:
  int kp_, kd_;
};

/// PID with model feedforward and conditional-integration anti-windup, per axis:
///
///     tau = feedforward + kp e + kd e' + ki z,    z[k+1] = z[k] + Ts e[k]
///
/// Anti-windup (clamping): the integrator z is frozen at a sample when the previous command
/// was clipped by the actuator and the error would push the command further into the limit
/// (sgn(e) == sgn(commanded - applied)). Integrating then would only store charge that
/// overshoots when the limit releases; freezing keeps z bounded by its value at saturation.
///
/// Gains: kp [N/m], kd [N s/m], ki [N/(m s)]. State: z [m s]. Signal: integral force [N].
class PidController final : public Controller {
 public:
  PidController(GainVector gains, FeedDrive nominal, double sample_time);
  static std::vector<GainSpec> gain_specs();

  std::vector<std::string> state_names() const override { return {"error_integral"}; }
  std::vector<std::string> signal_names() const override { return {"integral_force"}; }
  void initialize(ControllerState& state, const ControllerInput& input) const override;
  void compute(ControllerState& state, const ControllerInput& input,
               std::span<double> force) const override;

 private:
  int kp_, kd_, ki_;
};

/// m0 q_ref'' + c0 q_ref' + L0 f(q_ref') for one axis.
double model_feedforward(const AxisParameters& nominal, const FrictionModel& friction,
                         const AxisReference& reference);

}  // namespace feedtune
