#pragma once
// Results JSON of `feedtune identify-gantry` (kind "identify_gantry", schema_version 1; format:
// results/README.md, "Gantry identification").
//
// Besides every estimator's estimates, intervals, correlation, fit, whiteness and Ceres report,
// the document carries a `gantry` block in the trial file's own format (scenarios/README.md,
// "Gantry trials", the keys io/gantry_json.h reads): the identified plant, ready to be pasted
// into a gantry trial file as its `gantry` block (the flexure halves are the fitted sums / 2).

#include "identification/gantry_identify.h"
#include "io/identification_report_json.h"
#include "io/log_csv.h"

#include <nlohmann/json.hpp>

#include <vector>

namespace feedtune {

/// The whole results document. `context` comes from make_context (io/results_json.h). The
/// gantry block (top level, and each estimator's) is written for an estimator that passed, or
/// with `accept_failed`; `status` and `reasons` say which.
nlohmann::ordered_json gantry_identification_results_json(
    const GantryIdentificationSummary& summary, const std::vector<MotionLog>& estimation,
    const std::vector<MotionLog>& validation, const LogFormat& format,
    const GantryIdentificationOptions& options, const nlohmann::ordered_json& context,
    bool accept_failed = false);

/// The validation log (io/identification_report_json.h) of the selected estimator: axes x1, x2,
/// y of the held-out logs (the estimation logs when nothing is held out; logs as passed to
/// identify_gantry). `max_rows` >= 2.
ValidationLog gantry_validation_log(const GantryIdentificationSummary& summary,
                                    const std::vector<MotionLog>& estimation,
                                    const std::vector<MotionLog>& validation,
                                    int max_rows = kValidationLogMaxRows);

}  // namespace feedtune
