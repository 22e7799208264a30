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

#include "identification/identify.h"
#include "io/log_csv.h"

#include <nlohmann/json.hpp>

#include <vector>

namespace feedtune {

/// The scenario plant block of one estimator's estimates (axes in log order).
nlohmann::ordered_json identified_plant_json(const EstimatorResult& result,
                                             const IdentificationOptions& options,
                                             const std::vector<MotionLog>& logs);

/// The constant-bias disturbances of one estimator's estimates, one per axis.
nlohmann::ordered_json identified_disturbances_json(const EstimatorResult& result);

/// The whole results document. `context` comes from make_context (io/results_json.h).
nlohmann::ordered_json identification_results_json(const IdentificationSummary& summary,
                                                   const std::vector<MotionLog>& estimation,
                                                   const std::vector<MotionLog>& validation,
                                                   const LogFormat& format,
                                                   const IdentificationOptions& options,
                                                   const nlohmann::ordered_json& context);

}  // namespace feedtune
