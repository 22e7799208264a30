#include "controller/pid.h"

#include "core/lanes.h"
#include "plant/friction_lanes.h"

#include <utility>

namespace feedtune {

namespace {

/// What the PD and PID kernels share, gathered for one channel of the lanes: the tracking
/// errors and the model feedforward m0 q_ref'' + c0 q_ref' + L0 f(q_ref') of the nominal axis.
struct ChannelLanes {
  Lanes e, de, feedforward;
};

ChannelLanes channel_lanes(std::span<const ControllerLane> lanes, std::size_t a) {
  // Idle lanes (fewer runs than kMaxLanes) repeat lane 0; their results are not stored.
  const auto lane = [&](std::size_t l) -> const ControllerLane& {
    return lanes[l < lanes.size() ? l : 0];
  };
  const auto input = [&](auto field) {
    return Lanes::gather([&](std::size_t l) { return field(*lane(l).input); });
  };
  const Lanes rp = input([&](const ControllerInput& in) { return in.reference[a].position; });
  const Lanes rv = input([&](const ControllerInput& in) { return in.reference[a].velocity; });
  const Lanes ra = input([&](const ControllerInput& in) { return in.reference[a].acceleration; });
  const Lanes yp = input([&](const ControllerInput& in) { return in.measurement[a].position; });
  const Lanes yv = input([&](const ControllerInput& in) { return in.measurement[a].velocity; });
  const Lanes mass =
      Lanes::gather([&](std::size_t l) { return lane(l).controller->nominal().axes[a].mass; });
  const FrictionLanes friction = FrictionLanes::gather(
      [&](std::size_t l) -> const AxisParameters& { return lane(l).controller->nominal().axes[a]; },
      [&](std::size_t l) -> const FrictionModel& { return lane(l).controller->nominal().friction; });
  return {rp - yp, rv - yv, mass * ra + friction.force(rv)};
}

/// Gain `index` of each lane's controller.
Lanes gain_lanes(std::span<const ControllerLane> lanes, int index) {
  return Lanes::gather([&](std::size_t l) {
    return lanes[l < lanes.size() ? l : 0].controller->gains().value(index);
  });
}

}  // namespace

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

void PdFeedforwardController::compute(ControllerState& state, const ControllerInput& in,
                                      std::span<double> force) const {
  const ControllerLane lane{this, &state, &in, force.data()};
  compute_lanes(std::span<const ControllerLane>(&lane, 1));
}

void PdFeedforwardController::compute_lanes(std::span<const ControllerLane> lanes) const {
  const Lanes kp = gain_lanes(lanes, kp_), kd = gain_lanes(lanes, kd_);
  for (std::size_t a = 0; a < lanes.front().input->reference.size(); ++a) {
    const ChannelLanes c = channel_lanes(lanes, a);
    const auto force = (c.feedforward + kp * c.e + kd * c.de).values();
    for (std::size_t l = 0; l < lanes.size(); ++l) lanes[l].force[a] = force[l];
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
  const ControllerLane lane{this, &state, &in, force.data()};
  compute_lanes(std::span<const ControllerLane>(&lane, 1));
}

void PidController::compute_lanes(std::span<const ControllerLane> lanes) const {
  const Lanes kp = gain_lanes(lanes, kp_), kd = gain_lanes(lanes, kd_), ki = gain_lanes(lanes, ki_);
  const double ts = sample_time();
  const auto lane = [&](std::size_t l) -> const ControllerLane& {
    return lanes[l < lanes.size() ? l : 0];
  };
  for (std::size_t a = 0; a < lanes.front().input->reference.size(); ++a) {
    const int axis = static_cast<int>(a);
    const ChannelLanes c = channel_lanes(lanes, a);
    const Lanes commanded =
        Lanes::gather([&](std::size_t l) { return lane(l).input->actuator[a].commanded; });
    const Lanes applied =
        Lanes::gather([&](std::size_t l) { return lane(l).input->actuator[a].applied; });
    const Lanes integral =
        Lanes::gather([&](std::size_t l) { return lane(l).state->axis_states(axis)[0]; });
    // The integrator holds while the error would wind it further into a saturated actuator.
    const Lanes one(1.0);
    const Lanes winding_up = (one - equal_as_one(commanded, applied)) *
                             equal_as_one(sign(c.e), sign(commanded - applied));
    const Lanes next = select_where(winding_up, integral, integral + ts * c.e);
    const Lanes integral_force = ki * next;
    const auto force = (c.feedforward + kp * c.e + kd * c.de + integral_force).values();
    const auto next_value = next.values(), integral_force_value = integral_force.values();
    for (std::size_t l = 0; l < lanes.size(); ++l) {
      lanes[l].force[a] = force[l];
      lanes[l].state->axis_states(axis)[0] = next_value[l];
      lanes[l].state->axis_signals(axis)[0] = integral_force_value[l];
    }
  }
}

}  // namespace feedtune
