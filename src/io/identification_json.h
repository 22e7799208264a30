#pragma once
// Results JSON of `feedtune identify` (format: README, "System identification").
//
// Besides every estimator's estimates, intervals, correlation, fit, whiteness and Ceres
// report, the document carries blocks in the scenario file's own formats
// (scenarios/README.md), so they can be pasted into a scenario or a study:
//   "plant":        {"preset", "axes": [{mass_kg, viscous_n_s_per_m, coulomb_n, ...}], "friction"}
//   "disturbances": [{"kind": "constant", "force_n": d, "axes": [i]}, ...]   (the bias)
//   "uncertainty":  relative intervals per axis and parameter_mismatch entries at the lower
//                   and upper ends, and study "plants" entries built from them.
//
// Next to the document `feedtune identify` writes the validation log (validation_log below), a
// CSV of measured and simulated positions on the held-out data, for reports.

#include "identification/identify.h"
#include "io/identification_report_json.h"
#include "io/log_csv.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

/// The scenario plant block of one estimator's estimates (axes in log order).
nlohmann::ordered_json identified_plant_json(const EstimatorResult& result,
                                             const IdentificationOptions& options,
                                             const std::vector<MotionLog>& logs);

/// The constant-bias disturbances of one estimator's estimates, one per axis.
nlohmann::ordered_json identified_disturbances_json(const EstimatorResult& result);

/// The whole results document. `context` comes from make_context (io/results_json.h). The
/// plant, disturbances and uncertainty blocks are written when the plant block's estimator
/// passed (summary.failed() false) or with `accept_failed`; `status` and `reasons` say which.
nlohmann::ordered_json identification_results_json(const IdentificationSummary& summary,
                                                   const std::vector<MotionLog>& estimation,
                                                   const std::vector<MotionLog>& validation,
                                                   const LogFormat& format,
                                                   const IdentificationOptions& options,
                                                   const nlohmann::ordered_json& context,
                                                   bool accept_failed = false);

/// The validation log (io/identification_report_json.h) of `summary` (logs as passed to
/// identify()). `max_rows` >= 2.
ValidationLog validation_log(const IdentificationSummary& summary,
                             const std::vector<MotionLog>& estimation,
                             const std::vector<MotionLog>& validation,
                             int max_rows = kValidationLogMaxRows);

}  // namespace feedtune
