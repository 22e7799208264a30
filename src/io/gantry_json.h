#pragma once
// Gantry trial files (format: scenarios/README.md, "Gantry trials") and their results.

#include "gantry/trials.h"
#include "io/json_reader.h"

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

/// The size rules (check_trials_size) for `feedtune trials` on the scenario: its controllers
/// run at once on the OpenMP threads, with the options' log.
SizeCheck check_gantry_scenario_size(const GantryScenario& scenario);

/// A `gantry` block (every key optional, defaults of GantryParameters; unknown keys rejected).
GantryParameters read_gantry_parameters(JsonReader& block);

/// The `gantry` block of any JSON file that has one at its top level (a trial file, the results
/// of `feedtune identify-gantry`); a trial file without one gives the defaults (after the whole
/// file is checked). Throws InputError.
GantryParameters load_gantry_parameters(const std::string& path);

/// A complete `gantry` block, every key read_gantry_parameters reads.
nlohmann::ordered_json gantry_parameters_json(const GantryParameters& parameters);

/// The results document, kind "trials": per controller, per trial metrics.
nlohmann::ordered_json gantry_results_json(const GantryScenario& scenario, const std::vector<GantryRun>& runs,
                                           const nlohmann::ordered_json& context);

}  // namespace feedtune
