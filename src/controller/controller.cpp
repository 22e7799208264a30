#include "controller/controller.h"

#include "plant/feed_drive_plant.h"

#include <fmt/format.h>

#include <stdexcept>
#include <utility>

namespace feedtune {

Controller::Controller(std::string type, GainVector gains, FeedDrive nominal, double sample_time)
    : type_(std::move(type)), gains_(std::move(gains)), nominal_(std::move(nominal)),
      sample_time_(sample_time) {
  if (!(sample_time_ > 0.0)) {
    throw std::invalid_argument(fmt::format("{}: sample time {} s must be > 0", type_, sample_time_));
  }
  if (const std::string err = validate(nominal_); !err.empty()) {
    throw std::invalid_argument(fmt::format("{}: nominal plant: {}", type_, err));
  }
}

ControllerState Controller::make_state() const {
  ControllerState s;
  s.axes = nominal_.axis_count();
  s.states_per_axis = static_cast<int>(state_names().size());
  s.signals_per_axis = static_cast<int>(signal_names().size());
  s.states.assign(static_cast<std::size_t>(s.axes * s.states_per_axis), 0.0);
  s.signals.assign(static_cast<std::size_t>(s.axes * s.signals_per_axis), 0.0);
  return s;
}

void Controller::compute_lanes(std::span<const ControllerLane> lanes) const {
  for (const ControllerLane& lane : lanes) {
    lane.controller->compute(*lane.state, *lane.input,
                             std::span<double>(lane.force, lane.input->reference.size()));
  }
}

ChannelLanes channel_lanes(std::span<const ControllerLane> lanes, std::size_t a) {
  const auto lane = [&](std::size_t l) -> const ControllerLane& {
    return lanes[l < lanes.size() ? l : 0];
  };
  ChannelLanes c;
  for (std::size_t l = 0; l < kMaxLanes; ++l) {
    const ControllerInput& in = *lane(l).input;
    c.rp[l] = in.reference[a].position;
    c.rv[l] = in.reference[a].velocity;
    c.ra[l] = in.reference[a].acceleration;
    c.yp[l] = in.measurement[a].position;
    c.yv[l] = in.measurement[a].velocity;
    c.ya[l] = in.measurement[a].acceleration;
    c.commanded[l] = in.actuator[a].commanded;
    c.applied[l] = in.actuator[a].applied;
    c.mass[l] = lane(l).controller->nominal().axes[a].mass;
  }
  c.friction = friction_lanes(
      [&](std::size_t l) -> const AxisParameters& { return lane(l).controller->nominal().axes[a]; },
      [&](std::size_t l) -> const FrictionModel& { return lane(l).controller->nominal().friction; });
  return c;
}

}  // namespace feedtune
