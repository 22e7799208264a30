#pragma once
// Shared helpers for the tests: small scenario builders.

#include "controller/registry.h"
#include "disturbance/disturbance.h"
#include "plant/feed_drive.h"
#include "sim/simulator.h"
#include "trajectory/builtin.h"

#include <map>
#include <string>

namespace feedtune::testing {

inline ControllerPtr controller(const std::string& type, const FeedDrive& nominal, double ts,
                                const std::map<std::string, double>& gains = {}) {
  GainVector g(controller_gain_specs(type));
  for (const auto& [name, value] : gains) g.set(name, value);
  return make_controller(type, g, nominal, ts);
}

inline TrajectoryPtr butterfly() { return make_butterfly(ButterflyOptions{}); }

}  // namespace feedtune::testing
