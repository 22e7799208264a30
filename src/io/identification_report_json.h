#pragma once
// JSON of the report structs every identification result carries (identification/identify.h,
// statistics.h): the Ceres solve, the residual whiteness test and the covariance. Used by the
// gantry's results (io/gantry_identification_json.cpp); identification_json.cpp writes the same
// fields with private code and can switch to these.

#include "identification/identify.h"

#include <nlohmann/json.hpp>

#include <string>

namespace feedtune {

/// {brief_report, termination, message, converged, usable, iterations, initial_cost, final_cost}
nlohmann::ordered_json solver_report_json(const SolverReport& report);

/// {test: "ljung_box", lags, lag_stride_samples, samples, q_statistic, p_value,
///  white_at_5_percent, autocorrelation}
nlohmann::ordered_json whiteness_json(const WhitenessTest& test);

/// {available, method, block_length_samples, blocks, correlation_length_samples, t_quantile,
///  message (when not available)}
nlohmann::ordered_json covariance_report_json(const CovarianceReport& report,
                                              const std::string& method);

}  // namespace feedtune
