#pragma once
// Scenario: everything one `feedtune simulate` needs, as domain objects (no JSON here).

#include "controller/controller.h"
#include "disturbance/disturbance.h"
#include "plant/feed_drive.h"
#include "sim/simulator.h"
#include "trajectory/trajectory.h"

#include <string>
#include <vector>

namespace feedtune {

/// One controller of a scenario, under a display name.
struct ScenarioController {
  std::string name;
  ControllerPtr controller;
};

struct Scenario {
  std::string name;
  std::string description;
  std::string source_file;   ///< where it was read from ("" if built in code)
  FeedDrive nominal;         ///< what the controllers know
  FeedDrive truth;           ///< the simulated machine (nominal with mismatch applied)
  DisturbanceSet disturbances;
  TrajectoryPtr trajectory;
  std::vector<ScenarioController> controllers;
  SimulationOptions options;
};

/// One simulated controller of a scenario.
struct ScenarioRun {
  std::string controller_name;
  SimulationSummary summary;
};

/// Simulates every controller of the scenario in order.
std::vector<ScenarioRun> run_scenario(const Scenario& scenario);

}  // namespace feedtune
