#pragma once
// The gantry's parameter block in JSON (format: scenarios/README.md, "Gantry plant"): read in a
// scenario's `plant` (model "gantry"), written by `feedtune identify-gantry`.

#include "io/json_reader.h"
#include "plant/gantry_plant.h"

#include <nlohmann/json.hpp>

#include <string>

namespace feedtune {

/// A `gantry` block (every key optional, defaults of GantryParameters; unknown keys rejected).
GantryParameters read_gantry_parameters(JsonReader& block);

/// The gantry parameters of a JSON file: its top-level `gantry` block (the results of
/// `feedtune identify-gantry`), or the nominal plant of a gantry scenario (read and checked
/// whole). Throws InputError.
GantryParameters load_gantry_parameters(const std::string& path);

/// A complete `gantry` block, every key read_gantry_parameters reads.
nlohmann::ordered_json gantry_parameters_json(const GantryParameters& parameters);

/// A scenario's `plant` block for the gantry: model, parameters and motor.
nlohmann::ordered_json gantry_plant_json(const GantryPlant& plant);

}  // namespace feedtune
