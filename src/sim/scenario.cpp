#include "sim/scenario.h"

namespace feedtune {

std::vector<ScenarioRun> run_scenario(const Scenario& scenario) {
  std::vector<ScenarioRun> runs;
  runs.reserve(scenario.controllers.size());
  for (const ScenarioController& c : scenario.controllers) {
    runs.push_back(ScenarioRun{c.name, simulate(scenario.truth, scenario.disturbances,
                                                 *scenario.trajectory, *c.controller,
                                                 scenario.options)});
  }
  return runs;
}

}  // namespace feedtune
