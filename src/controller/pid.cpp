#include "controller/pid.h"

#include "lanes/kernels.h"

#include <utility>

namespace feedtune {

namespace {

/// Gain `index` of each lane's controller (idle lanes, beyond the runs, repeat lane 0).
LaneValues gain_lanes(std::span<const ControllerLane> lanes, int index) {
  LaneValues v;
  for (std::size_t l = 0; l < kMaxLanes; ++l) {
    v[l] = lanes[l < lanes.size() ? l : 0].controller->gains().value(index);
  }
  return v;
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
  const LaneValues kp = gain_lanes(lanes, kp_), kd = gain_lanes(lanes, kd_);
  LaneValues force;
  for (std::size_t a = 0; a < lanes.front().input->reference.size(); ++a) {
    pd_law(lanes.size(), channel_lanes(lanes, a), kp, kd, force);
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
  PidLanes pid;
  pid.kp = gain_lanes(lanes, kp_);
  pid.kd = gain_lanes(lanes, kd_);
  pid.ki = gain_lanes(lanes, ki_);
  for (std::size_t a = 0; a < lanes.front().input->reference.size(); ++a) {
    const int axis = static_cast<int>(a);
    for (std::size_t l = 0; l < kMaxLanes; ++l) {
      pid.integral[l] = lanes[l < lanes.size() ? l : 0].state->axis_states(axis)[0];
    }
    pid_law(lanes.size(), channel_lanes(lanes, a), pid, sample_time());
    for (std::size_t l = 0; l < lanes.size(); ++l) {
      lanes[l].force[a] = pid.force[l];
      lanes[l].state->axis_states(axis)[0] = pid.integral[l];
      lanes[l].state->axis_signals(axis)[0] = pid.integral_force[l];
    }
  }
}

}  // namespace feedtune
