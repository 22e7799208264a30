#pragma once
// Scenario: everything one `feedtune simulate` needs, as domain objects (no JSON here).

#include "controller/controller.h"
#include "disturbance/disturbance.h"
#include "plant/feed_drive.h"
#include "plant/plant.h"
#include "sim/learning.h"
#include "sim/simulator.h"
#include "trajectory/trajectory.h"

#include <string>
#include <vector>

namespace feedtune {

/// One controller of a scenario, under a display name.
struct ScenarioController {
  std::string name;
  ControllerPtr controller;
  /// Whether the scenario's learning law runs around it between trials (with trials > 1).
  bool learning = true;
};

struct Scenario {
  std::string name;
  std::string description;
  std::string source_file;   ///< where it was read from ("" if built in code)
  PlantPtr nominal;          ///< what the controllers know (its channel models)
  PlantPtr truth;            ///< the simulated machine (nominal with mismatch applied)
  DisturbanceSet disturbances;
  TrajectoryPtr trajectory;
  std::vector<ScenarioController> controllers;
  SimulationOptions options;
  TrialPlan trials;          ///< one trial unless the scenario asks for learning trials
};

/// One simulated controller of a scenario.
struct ScenarioRun {
  std::string controller_name;
  /// The headline: the last trial run (its status, reason and metrics), with the logged
  /// trial's time series.
  SimulationSummary summary;
  /// Every trial when the scenario runs more than one (their logs dropped), else empty.
  std::vector<SimulationSummary> trials;
  int logged_trial = 0;  ///< 1-based trial in summary.log; 0 without a log
};

/// Runs one controller of the scenario over its trials.
ScenarioRun run_controller(const Scenario& scenario, const ScenarioController& controller);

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
