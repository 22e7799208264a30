#include "controller/controller.h"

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

}  // namespace feedtune
