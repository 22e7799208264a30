#pragma once
// The controller types a scenario can name, and how to build them.

#include "controller/controller.h"

#include <string_view>

namespace feedtune {

/// Every registered controller type, for example "pd", "pid".
std::vector<std::string> controller_types();

/// The gain declarations of a type. Throws std::invalid_argument for an unknown type.
std::vector<GainSpec> controller_gain_specs(std::string_view type);

/// Builds a controller. Throws std::invalid_argument for an unknown type or bad arguments.
ControllerPtr make_controller(std::string_view type, const GainVector& gains,
                              const FeedDrive& nominal, double sample_time);

}  // namespace feedtune
