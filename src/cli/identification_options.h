#pragma once
// What `feedtune identify` (the feed drive) and `feedtune identify-gantry` share on the command
// line: how logs are read (columns, units, currents), which logs estimate and which validate,
// the estimators' numerical options, and how the results and their validation log are written.
// Each command adds its own model options on top (identify_command.h,
// identify_gantry_command.h).

#include "core/input_error.h"
#include "identification/identify.h"
#include "io/identification_report_json.h"
#include "io/log_csv.h"

#include "io/output_files.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

/// Log columns and units (README, "System identification", "Logs").
struct LogFormatArguments {
  std::vector<std::string> axes;  ///< axis names (identify only; the gantry's are x1, x2, y)
  std::string time_column = "t";
  std::string time_unit = "s";        ///< s | ms | us
  std::string position_unit = "m";    ///< m | mm | um | counts
  double encoder_resolution_m = 0.0;  ///< m per count (counts)
  std::vector<std::string> position_columns, force_columns, current_columns,
      velocity_columns;                      ///< AXIS=COLUMN
  std::vector<std::string> force_constants;  ///< AXIS=N_PER_A or one value for every axis
  double interval_tolerance = 0.01;
  int minimum_samples = 200;
  std::string delimiter = "auto";  ///< auto | , | ; | tab
};

/// The logs, the estimators' shared options and the output.
struct EstimationArguments {
  std::vector<std::string> logs;      ///< estimation logs
  std::vector<std::string> validate;  ///< held-out logs (fit only)
  std::string output;  ///< default results/<first log stem>_<suffix>.json; "-": stdout
  bool force = false;  ///< replace outputs another command or input wrote
  std::string estimator = "simulation";  ///< simulation | equation
  double holdout_fraction = 0.0;
  std::string loss = "none";  ///< none | huber | cauchy
  double loss_threshold = 0.0;
  double filter_hz = 50.0;
  double min_speed = 2e-3;
  double segment_s = 0.05;
  int substeps = 4;
  double continuity_weight = 100.0;
  int max_iterations = 0;  ///< 0: the command's own default (EstimationOptions)
  double confidence = 0.95;
  int threads = 1;
  bool quiet = false;
  bool drop_outliers = false;  ///< cut logs at position jumps instead of refusing them
  bool accept_failed = false;  ///< write the block of a failed fit anyway, and exit 0
};

/// Exit code of a fit that failed (did not converge, ended at a bound, is rank deficient or has
/// no intervals) without --accept-failed: the results say why; no block is offered.
inline constexpr int kExitFitFailed = 3;

/// What a command's help says where the two differ.
struct IdentificationHelp {
  std::string what;           ///< "plant" or "gantry": the block the estimator writes
  std::string default_axes;   ///< how axes are chosen; empty: the command has fixed axes
  std::string log_source;     ///< what writes the logs it reads by default
  std::string output_suffix;  ///< "identify" or "identify_gantry"
};

/// Adds the positional logs, -o, --validate, --holdout-fraction, --estimator, the "Log format"
/// group, and the shared estimator options (group "Estimators"), bound to `e` and `f`.
void add_identification_options(CLI::App* command, EstimationArguments& e, LogFormatArguments& f,
                                const IdentificationHelp& help);

/// The log format of the arguments. With `fixed_axes` (the gantry's x1, x2, y) the axes are
/// those, and --position-column etc. may name only them; else --axes, or the axes the column
/// options name, or the reader's default (x and y where found). Throws InputError naming the
/// option.
LogFormat log_format(const LogFormatArguments& arguments,
                     const std::vector<std::string>& fixed_axes = {});

/// RobustLoss of --loss, with its threshold (0: the loss's default).
RobustLoss robust_loss(const EstimationArguments& arguments);

/// Prints one progress line to stderr (whole lines, so lines of parallel axes do not mix).
void print_progress(const std::string& line);

/// The shared estimator options into either command's options (IdentificationOptions,
/// GantryIdentificationOptions: the same field names), then checked with their validate();
/// throws InputError on the first problem.
template <class Options>
void apply_estimation_arguments(const EstimationArguments& e, Options& o) {
  o.estimator = e.estimator == "equation" ? Estimator::kEquationError : Estimator::kSimulationError;
  o.loss = robust_loss(e);
  o.loss_threshold = e.loss_threshold;
  o.filter_cutoff_hz = e.filter_hz;
  o.min_speed_m_per_s = e.min_speed;
  o.segment_s = e.segment_s;
  o.continuity_weight = e.continuity_weight;
  if (e.max_iterations > 0) o.simulation_error_iterations = e.max_iterations;
  o.confidence = e.confidence;
  o.threads = e.threads;
  if (!e.quiet) o.progress = print_progress;
  if (const std::string err = validate(o); !err.empty())
    throw InputError("command line", "options", "", err);
}

/// Estimation and validation logs: read, with --holdout-fraction each estimation log's tail
/// moved to validation, then screened for position jumps (identification/log_screening.h):
/// refused, or with --drop-outliers cut into pieces. Throws InputError for a bad log, a jump or
/// a split leaving too few samples.
struct IdentificationLogs {
  std::vector<MotionLog> estimation, validation;
};
IdentificationLogs read_identification_logs(const EstimationArguments& arguments,
                                            const LogFormat& format);

/// Where results and their validation log go, checked before anything is read (the rules of
/// io/output_files.h): -o or results/<first log stem>_<suffix>.json, and
/// <results stem>_validation.csv beside it (not written with -o -). `extra_inputs`: files the
/// command reads besides the logs (identify-gantry's --gantry).
struct IdentificationOutput {
  OutputFiles files;
  std::string validation_log;  ///< empty with -o -
};
IdentificationOutput identification_output(const EstimationArguments& arguments,
                                           const std::string& suffix,
                                           const std::vector<std::string>& extra_inputs = {});

/// Writes the validation log, then the results naming it (relative to their folder): the
/// results never name a file that is not there. Adds the provenance to the results' context.
void write_identification_results(const IdentificationOutput& output,
                                  nlohmann::ordered_json results, const ValidationLog& log);

/// Prints where the results and the validation log went.
void print_written(const IdentificationOutput& output);

/// The exit code of a finished identification: 0, or kExitFitFailed when the fit `failed`
/// without --accept-failed (then, unless quiet, one line on stderr saying so and that no `what`
/// block was written).
int fit_outcome(bool failed, const EstimationArguments& arguments, const std::string& what);

}  // namespace feedtune
