#pragma once
// Tuning job files and tuning results (formats: tuner/README.md and results/README.md).

#include "tuner.h"

#include <nlohmann/json.hpp>

#include <string>

namespace feedtune {

/// Reads and validates a job file: every error names the file, the JSON pointer, the value
/// and the rule (InputError). The scenario set is expanded and validated here, before any
/// simulation runs. Constraints on the worst-case max contour error or saturation time also
/// tighten every scenario's abort bounds (a run past them is infeasible anyway).
TuningJob load_tuning_job(const std::string& path);

/// One evaluation as JSON (the results' "evaluations" entries and the checkpoint lines).
nlohmann::ordered_json evaluation_to_json(const TuningJob& job, const Evaluation& e);
/// Back from a checkpoint line; throws std::invalid_argument on a malformed record.
Evaluation evaluation_from_json(const nlohmann::ordered_json& j);

/// The results document (kind "tune"). `points_file` is the scenario file written beside it
/// for the chosen points (may be empty).
nlohmann::ordered_json tuning_results_json(const TuningJob& job, const TuningResult& result,
                                           const nlohmann::ordered_json& context, const std::string& points_file);

/// A scenario file that compares the chosen points (reference, knee, most accurate, most
/// frugal; with three objectives the best of objective 2 too) on the set's first scenario:
/// `feedtune simulate` runs it as it is.
nlohmann::json chosen_points_scenario(const TuningJob& job, const TuningResult& result);

}  // namespace feedtune
