#pragma once
// JSON of the pieces every identification result carries (identification/identify.h,
// statistics.h), for the feed drive's results (io/identification_json.cpp) and the gantry's
// (io/gantry_identification_json.cpp): a parameter estimate, a log, the Ceres solve, the
// residual whiteness test, the covariance, and the validation log that reports plot (the
// measured and the free-running model's positions, written beside the results as CSV).

#include "identification/identify.h"
#include "io/log_csv.h"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace feedtune {

/// {value, unit (when known), standard_error, standard_error_white, lower, upper,
///  relative_lower, relative_upper (when `relative`: bounds / value - 1), fixed (only when true)}
nlohmann::ordered_json parameter_estimate_json(const ParameterEstimate& estimate, bool relative);

/// {file, role, samples, sample_time_s, duration_s, axes: [names]}
nlohmann::ordered_json log_json(const MotionLog& log, const char* role);

/// How a log was read: {time_column, seconds_per_time_unit, position_unit,
/// encoder_resolution_m (counts only), interval_tolerance, minimum_samples, axes: [{axis,
/// position_column, force_column | current_column and force_constant_n_per_a,
/// velocity_column (when read)}]}, the axes as `logs` carry them.
nlohmann::ordered_json log_format_json(const LogFormat& format, const std::vector<MotionLog>& logs);

/// `context` (io/results_json.h make_context) with Ceres' version among its libraries.
nlohmann::ordered_json with_ceres_version(nlohmann::ordered_json context);

/// {brief_report, termination, message, converged, usable, iterations, initial_cost, final_cost}
nlohmann::ordered_json solver_report_json(const SolverReport& report);

/// {test: "ljung_box", lags, lag_stride_samples, samples, q_statistic, p_value,
///  white_at_5_percent, autocorrelation}
nlohmann::ordered_json whiteness_json(const WhitenessTest& test);

/// {available, method, block_length_samples, blocks, correlation_length_samples, t_quantile,
///  identifiability (null when not computed), message (when not available)}
nlohmann::ordered_json covariance_report_json(const CovarianceReport& report,
                                              const std::string& method);

/// Schema version of both identification results (2: `status`, `reasons`, blocks only for
/// accepted fits; results/README.md).
inline constexpr int kIdentificationSchemaVersion = 2;

/// [{reason, parameters, message}] (FitProblem).
nlohmann::ordered_json problems_json(const std::vector<FitProblem>& problems);

/// "failed" or "ok".
const char* fit_status(bool failed);

// ---------------------------------------------------------------------------------------
// The validation log.

/// Rows kept per log and axis at most (every k-th sample and the last).
inline constexpr int kValidationLogMaxRows = 20000;

/// The validation log: for the selected estimator (the plant block's), per held-out log (the
/// `--validate` logs and held-out tails; the estimation logs when nothing is held out) and
/// axis, the measured position, the free-running model's simulated position (the one its fit
/// scores) and the residual measured - simulated.
struct ValidationLog {
  /// CSV text: header `log,axis,t,measured_m,simulated_m,residual_m`, then one row per kept
  /// sample, by log, axis and time. `log` indexes the results' "logs" array, `axis` is its
  /// name, t [s] the log's time, positions and residual [m]. Every `every`-th sample is kept,
  /// every = ceil(samples / max_rows), and the last one.
  std::string csv;
  /// The results' "validation_log" block: estimator, held_out, columns, and per log
  /// {log, file, axes, samples, every, rows}.
  nlohmann::ordered_json description;
};

/// One axis of one validation log: measured and simulated positions, one per sample.
struct ValidationChannel {
  std::string axis;
  const std::vector<double>* measured = nullptr;
  const std::vector<double>* simulated = nullptr;
};

/// One log of the validation log: its index in the results' "logs", and its channels.
struct ValidationSeries {
  std::size_t log = 0;
  const MotionLog* record = nullptr;
  std::vector<ValidationChannel> channels;
};

/// Builds a validation log from the selected estimator's free runs. Throws std::logic_error when
/// a channel's length differs from its log's; `max_rows` >= 2.
ValidationLog make_validation_log(const std::string& estimator, bool held_out,
                                  const std::vector<ValidationSeries>& series, int max_rows);

/// The logs a validation log shows, as indices into estimation + validation: the validation
/// logs, or every estimation log when nothing is held out.
std::vector<std::size_t> validation_log_indices(std::size_t estimation_logs,
                                                std::size_t validation_logs);

}  // namespace feedtune
