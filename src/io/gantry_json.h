#pragma once
// Gantry trial files (format: scenarios/README.md, "Gantry trials") and their results.

#include "gantry/trials.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

struct GantryControllerSpec {
  std::string name;
  GantryControllerType type;
  GainVector gains;
};

struct GantryScenario {
  std::string name, description, source_file;
  GantryParameters plant;
  TrajectoryPtr trajectory;
  TrialOptions options;
  std::vector<GantryControllerSpec> controllers;
};

/// Reads and validates a gantry trial file; throws InputError (file, pointer, value, rule).
GantryScenario load_gantry_scenario(const std::string& path);

/// The results document, kind "trials": per controller, per trial metrics.
nlohmann::ordered_json gantry_results_json(const GantryScenario& scenario, const std::vector<GantryRun>& runs,
                                           const nlohmann::ordered_json& context);

}  // namespace feedtune
