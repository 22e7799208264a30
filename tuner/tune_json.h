#pragma once
// Tuning job files and tuning results (formats: tuner/README.md and results/README.md).

#include "tuner.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

/// "hybrid": NSPSO on a share of the budget (kHybridPopulationShare unless the job gives
/// population_share) between anchors and gap runs of the local algorithm (tuner/README.md,
/// "Population algorithms"). The default of a job that names no algorithm: the best mean and
/// worst seed of the algorithms measured on the test problems and the default job.
inline constexpr const char* kHybridAlgorithmName = "hybrid";
inline constexpr double kHybridPopulationShare = 0.5;
/// What a job's search.algorithm and `tune --algorithm` accept: search_algorithm_names() and
/// "hybrid".
const std::vector<std::string>& job_algorithm_names();
/// Sets the named algorithm; "hybrid" is NSPSO at kHybridPopulationShare (a share the job file
/// gave is kept when `keep_share`). Not a default any more after this.
void set_job_algorithm(TuningSearch& search, const std::string& name, bool keep_share);
/// A job that names no algorithm gets the hybrid when the budget holds it (two NSPSO
/// populations of 4 on its share: 15 evaluations at 0.5) and BOBYQA below. Runs after the job file
/// is read and again after a --evaluations override, so either budget decides.
void choose_default_algorithm(TuningSearch& search, int evaluations);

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
