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

/// Simulates every controller of the scenario in order. A run stopped by the options'
/// RunMonitor::cancel ends the list (it is the last, marked `interrupted`).
std::vector<ScenarioRun> run_scenario(const Scenario& scenario);

/// The size rules (run_size.h) for `feedtune simulate` on the scenario: the controllers run
/// one after the other, so one run's metrics buffers are kept at a time, but every
/// controller's log is kept until all are written, with the CSV text of one of them.
SizeCheck check_scenario_size(const Scenario& scenario);

/// Sample instants `feedtune simulate` runs over every controller (for its progress line).
std::int64_t scenario_samples(const Scenario& scenario);

}  // namespace feedtune
