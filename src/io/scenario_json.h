#pragma once
// Reading scenario files (format: scenarios/README.md).

#include "io/json_reader.h"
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

class JsonReader;

/// A trajectory object of a scenario (`kind` and its keys; see scenarios/README.md).
TrajectoryPtr read_trajectory(JsonReader reader, const std::string& base_dir);

/// Sets gains from a JSON object {name: value}, throwing InputError at pointer/name for an
/// unknown name, a non-number or a value out of bounds. Null `gains`: nothing to set.
void apply_gains(GainVector& gains, const nlohmann::json* values, const std::string& pointer,
                 const std::string& file);

/// An integer key in [1, INT_MAX] (a count such as substeps or trials); `fallback` when absent.
int read_count(JsonReader& reader, const std::string& key, int fallback);

/// Throws the InputError for a failed size check (run_size.h) of the run `document` (a
/// scenario or gantry trial file) describes. The field: `--log-every` (value `log_every`) when
/// the run fits without its log; /sample_time_s for a sample time below the minimum; else
/// /substeps (else /trials) for too many integration steps when the file sets it; else
/// where the duration comes from: /duration_s, the trajectory's duration_s (period_s for the
/// butterfly), or /sample_time_s when the duration is the trajectory's default.
[[noreturn]] void throw_size_error(const SizeCheck& check, const nlohmann::json& document,
                                   const std::string& file, int log_every);

}  // namespace feedtune
