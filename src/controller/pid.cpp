#include "controller/pid.h"

#include <utility>

namespace feedtune {

double model_feedforward(const AxisParameters& nominal, const FrictionModel& friction,
                         const AxisReference& r) {
  return nominal.mass * r.acceleration + friction_force(nominal, friction, r.velocity);
}

std::vector<GainSpec> PdFeedforwardController::gain_specs() {
  // Defaults: about 34 Hz bandwidth and damping ratio 0.64 on the 88 kg axis.
  return {
      {"kp", 4.0e6, 1.0e3, 1.0e9, GainScale::kLog, "N/m", "position stiffness"},
      {"kd", 2.4e4, 1.0e1, 1.0e7, GainScale::kLog, "N s/m", "velocity damping"},
  };
}

PdFeedforwardController::PdFeedforwardController(GainVector gains, FeedDrive nominal,
                                                 double sample_time)
    : Controller("pd", std::move(gains), std::move(nominal), sample_time),
      kp_(this->gains().index("kp")),
      kd_(this->gains().index("kd")) {}

void PdFeedforwardController::compute(ControllerState&, const ControllerInput& in,
                                      std::span<double> force) const {
  const double kp = gain(kp_), kd = gain(kd_);
  for (std::size_t i = 0; i < force.size(); ++i) {
    const AxisReference& r = in.reference[i];
    const AxisMeasurement& y = in.measurement[i];
    const double e = r.position - y.position;
    const double de = r.velocity - y.velocity;
    force[i] = model_feedforward(nominal().axes[i], nominal().friction, r) + kp * e + kd * de;
  }
}

std::vector<GainSpec> PidController::gain_specs() {
  // Defaults: the PD defaults plus an integral corner near 5 Hz (ki = kp * 2 pi * 5).
  return {
      {"kp", 4.0e6, 1.0e3, 1.0e9, GainScale::kLog, "N/m", "position stiffness"},
      {"kd", 2.4e4, 1.0e1, 1.0e7, GainScale::kLog, "N s/m", "velocity damping"},
      {"ki", 1.2e8, 1.0e0, 1.0e11, GainScale::kLog, "N/(m s)", "integral of position error"},
  };
}

PidController::PidController(GainVector gains, FeedDrive nominal, double sample_time)
    : Controller("pid", std::move(gains), std::move(nominal), sample_time),
      kp_(this->gains().index("kp")),
      kd_(this->gains().index("kd")),
      ki_(this->gains().index("ki")) {}

void PidController::initialize(ControllerState& state, const ControllerInput&) const {
  std::fill(state.states.begin(), state.states.end(), 0.0);
}

void PidController::compute(ControllerState& state, const ControllerInput& in,
                            std::span<double> force) const {
  const double kp = gain(kp_), kd = gain(kd_), ki = gain(ki_);
  const double ts = sample_time();
  for (std::size_t i = 0; i < force.size(); ++i) {
    const int axis = static_cast<int>(i);
    const AxisReference& r = in.reference[i];
    const AxisMeasurement& y = in.measurement[i];
    const AxisActuatorFeedback& act = in.actuator[i];
    const double e = r.position - y.position;
    const double de = r.velocity - y.velocity;
    double& z = state.axis_states(axis)[0];
    const double excess = act.commanded - act.applied;
    const bool winding_up = act.saturated() && sign(e) == sign(excess);
    if (!winding_up) z += ts * e;
    force[i] = model_feedforward(nominal().axes[i], nominal().friction, r) + kp * e + kd * de + ki * z;
    state.axis_signals(axis)[0] = ki * z;
  }
}

}  // namespace feedtune
