#pragma once
// Reading scenario files (format: scenarios/README.md).

#include "sim/scenario.h"

#include <nlohmann/json.hpp>

#include <string>

namespace feedtune {

/// Reads and validates a scenario file. Throws InputError naming the file, the field (JSON
/// pointer), the value and the rule for a missing file, malformed JSON, unknown key, wrong
/// type, missing field or non-physical value. Relative paths inside (user path CSV) are
/// resolved against the scenario file's folder.
Scenario load_scenario(const std::string& path);

/// The same from an already parsed document; `file` names it in errors, `base_dir` resolves
/// relative paths.
Scenario parse_scenario(const nlohmann::json& document, const std::string& file,
                        const std::string& base_dir);

/// Reads a JSON file, throwing InputError for a missing file or malformed JSON (with the
/// parser's line and column).
nlohmann::json read_json_file(const std::string& path);

}  // namespace feedtune
