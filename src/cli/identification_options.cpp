#include "cli/identification_options.h"

#include "cli/command_support.h"
#include "core/input_error.h"
#include "identification/log_screening.h"
#include "io/csv_table.h"
#include "io/results_json.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <utility>

namespace feedtune {

void add_identification_options(CLI::App* c, EstimationArguments& e, LogFormatArguments& f,
                                const IdentificationHelp& help) {
  c->add_option("logs", e.logs, "Estimation logs (CSV" + help.log_source + "), fitted jointly")
      ->required();
  c->add_option("-o,--output", e.output,
                "Results JSON, - for stdout (default results/<first log stem>_" +
                    help.output_suffix +
                    ".json); the validation log, measured and simulated positions, goes beside "
                    "it as <stem>_validation.csv");
  add_force_flag(c, e.force);
  c->add_option("--validate", e.validate,
                "Held-out logs: fit percentage only, not used to estimate");
  c->add_option("--holdout-fraction", e.holdout_fraction,
                "Also hold out this fraction at the end of each estimation log for validation")
      ->check(CLI::Range(0.0, 0.9));
  c->add_option("--estimator", e.estimator,
                "Estimator of the " + help.what +
                    " block: simulation (multiple shooting, started from equation error) or "
                    "equation (equation error only)")
      ->check(CLI::IsMember({"simulation", "equation"}));

  const std::string format_group = "Log format";
  if (!help.default_axes.empty()) {
    c->add_option("--axes", f.axes, "Axis names to identify (" + help.default_axes + ")")
        ->delimiter(',')
        ->group(format_group);
  }
  c->add_option("--time-column", f.time_column, "Time column")->group(format_group);
  c->add_option("--time-unit", f.time_unit, "Unit of the time column")
      ->check(CLI::IsMember({"s", "ms", "us"}))
      ->group(format_group);
  c->add_option("--position-unit", f.position_unit,
                "Unit of the position columns (and velocity per second)")
      ->check(CLI::IsMember({"m", "mm", "um", "counts"}))
      ->group(format_group);
  c->add_option("--encoder-resolution", f.encoder_resolution_m,
                "Metres per encoder count (with --position-unit counts)")
      ->check(positive_number())
      ->group(format_group);
  c->add_option("--position-column", f.position_columns,
                "AXIS=COLUMN (default meas_AXIS where the log has it, else pos_AXIS)")
      ->group(format_group);
  c->add_option("--force-column", f.force_columns,
                "AXIS=COLUMN, applied force in N (default force_AXIS)")
      ->group(format_group);
  c->add_option("--current-column", f.current_columns,
                "AXIS=COLUMN, motor current in A instead of a force")
      ->group(format_group);
  c->add_option("--force-constant", f.force_constants,
                "AXIS=N_PER_A, or one N_PER_A for every axis (with currents)")
      ->group(format_group);
  if (!help.default_axes.empty()) {
    c->add_option(
         "--velocity-column", f.velocity_columns,
         "AXIS=COLUMN, a measured velocity for the equation error (never read unless named)")
        ->group(format_group);
  }
  c->add_option("--interval-tolerance", f.interval_tolerance,
                "Accepted relative jitter of the sample interval")
      ->check(CLI::Range(1e-9, 0.49))
      ->group(format_group);
  c->add_option("--min-samples", f.minimum_samples, "Shorter logs are rejected")
      ->check(CLI::Range(3, 1 << 30))
      ->group(format_group);
  c->add_option("--delimiter", f.delimiter,
                "Field delimiter: auto (from the header line), ',', ';' or tab")
      ->check(CLI::Validator(
          [](std::string& value) {
            return delimiter_from_name(value) ? std::string()
                                              : std::string("expected auto, ',', ';' or tab");
          },
          "auto|,|;|tab"))
      ->capture_default_str()
      ->group(format_group);
  c->add_flag("--drop-outliers", e.drop_outliers,
              "Cut logs at position jumps no motion explains (refused by default) and fit the "
              "pieces as separate logs; pieces shorter than --min-samples are dropped")
      ->group(format_group);

  const std::string group = "Estimators";
  c->add_option("--loss", e.loss, "Robust loss for logs with outliers")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}))
      ->group(group);
  c->add_option("--loss-threshold", e.loss_threshold,
                "Robust loss threshold in robust noise scales (default 1.345 Huber, 2.385 Cauchy)")
      ->check(positive_number())
      ->group(group);
  c->add_option("--filter-hz", e.filter_hz,
                "Zero-phase low-pass of the equation error's derivatives [Hz]")
      ->check(positive_number())
      ->group(group);
  c->add_option("--min-speed", e.min_speed,
                "Equation error leaves out each axis's stretches slower than this [m/s]")
      ->check(non_negative_number())
      ->group(group);
  c->add_option("--segment", e.segment_s, "Multiple-shooting segment length [s]")
      ->check(positive_number())
      ->group(group);
  c->add_option("--substeps", e.substeps, "RK4 steps per sample in the simulation error")
      ->check(CLI::Range(1, 64))
      ->capture_default_str()
      ->group(group);
  c->add_option("--continuity-weight", e.continuity_weight,
                "Multiple-shooting defect weight (noise scales)")
      ->check(positive_number())
      ->group(group);
  c->add_option("--max-iterations", e.max_iterations,
                "Ceres iteration limit of the simulation error (default: identify 100, "
                "identify-gantry 30)")
      ->check(CLI::Range(1, 10000))
      ->group(group);
  c->add_option("--confidence", e.confidence, "Confidence level of the intervals")
      ->check(CLI::Range(0.5, 0.9999))
      ->group(group);
  c->add_flag("--accept-failed", e.accept_failed,
              "Write the " + help.what +
                  " block of a failed fit (not converged, at a bound, rank deficient, no "
                  "intervals) and exit 0; the results still say it failed")
      ->group(group);
  c->add_option("--threads", e.threads, "Ceres threads")->check(thread_count());
  c->add_flag("-q,--quiet", e.quiet, "Print nothing on success");
}

namespace {

using Pairs = std::vector<std::pair<std::string, std::string>>;

/// "AXIS=VALUE" pairs of a repeated option, in order.
Pairs pairs(const std::vector<std::string>& values, const std::string& option) {
  Pairs out;
  for (const std::string& v : values) {
    const std::size_t eq = v.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == v.size()) {
      throw InputError("command line", option, "'" + v + "'",
                       "expected AXIS=COLUMN, for example x=enc_x");
    }
    out.emplace_back(v.substr(0, eq), v.substr(eq + 1));
  }
  return out;
}

double parse_positive(const std::string& text, const std::string& option) {
  double value = 0.0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size() || !(value > 0.0) ||
      !std::isfinite(value)) {
    throw InputError("command line", option, "'" + text + "'", "expected a number > 0");
  }
  return value;
}

std::string find_column(const Pairs& list, const std::string& axis) {
  for (const auto& [name, column] : list) {
    if (name == axis) return column;
  }
  return {};
}

}  // namespace

LogFormat log_format(const LogFormatArguments& a, const std::vector<std::string>& fixed_axes) {
  LogFormat f;
  f.time_column = a.time_column;
  f.seconds_per_time_unit = a.time_unit == "ms" ? 1e-3 : (a.time_unit == "us" ? 1e-6 : 1.0);
  f.position_unit = a.position_unit == "mm"       ? PositionUnit::kMillimeter
                    : a.position_unit == "um"     ? PositionUnit::kMicrometer
                    : a.position_unit == "counts" ? PositionUnit::kCounts
                                                  : PositionUnit::kMeter;
  f.encoder_resolution_m = a.encoder_resolution_m;
  if (f.position_unit == PositionUnit::kCounts && !(a.encoder_resolution_m > 0.0)) {
    throw InputError("command line", "--encoder-resolution", "",
                     "positions in counts need the encoder resolution in m per count");
  }
  f.interval_tolerance = a.interval_tolerance;
  f.minimum_samples = a.minimum_samples;
  const std::optional<char> delimiter = delimiter_from_name(a.delimiter);
  if (!delimiter) {
    throw InputError("command line", "--delimiter", quote_for_message(a.delimiter),
                     "expected auto, ',', ';' or tab");
  }
  f.delimiter = *delimiter;

  const Pairs position = pairs(a.position_columns, "--position-column");
  const Pairs force = pairs(a.force_columns, "--force-column");
  const Pairs current = pairs(a.current_columns, "--current-column");
  const Pairs velocity = pairs(a.velocity_columns, "--velocity-column");
  // Axis names: fixed, or --axes, else those the mappings name, else the reader's default.
  std::vector<std::string> axes = fixed_axes.empty() ? a.axes : fixed_axes;
  if (axes.empty()) {
    for (const Pairs* list : {&position, &force, &current, &velocity}) {
      for (const auto& [axis, column] : *list) {
        if (std::find(axes.begin(), axes.end(), axis) == axes.end()) axes.push_back(axis);
      }
    }
  }
  std::map<std::string, double> constants;
  double every_axis = 0.0;
  for (const std::string& v : a.force_constants) {
    if (v.find('=') == std::string::npos) {
      every_axis = parse_positive(v, "--force-constant");
    } else {
      for (const auto& [axis, value] : pairs({v}, "--force-constant"))
        constants[axis] = parse_positive(value, "--force-constant");
    }
  }
  const std::string known =
      fixed_axes.empty() ? std::string("not in --axes") : "not one of the gantry's x1, x2, y";
  const auto check_axis = [&](const Pairs& list, const char* option) {
    for (const auto& [axis, column] : list) {
      if (std::find(axes.begin(), axes.end(), axis) == axes.end())
        throw InputError("command line", option, axis + "=" + column, "names an axis " + known);
    }
  };
  check_axis(position, "--position-column");
  check_axis(force, "--force-column");
  check_axis(current, "--current-column");
  check_axis(velocity, "--velocity-column");
  for (const auto& [axis, value] : constants) {
    if (std::find(axes.begin(), axes.end(), axis) == axes.end()) {
      throw InputError("command line", "--force-constant", fmt::format("{}={}", axis, value),
                       "names an axis " + known);
    }
  }
  for (const std::string& axis : axes) {
    AxisColumns c;
    c.axis = axis;
    c.position = find_column(position, axis);
    c.force = find_column(force, axis);
    c.current = find_column(current, axis);
    c.velocity = find_column(velocity, axis);
    if (!c.current.empty()) {
      if (!c.force.empty()) {
        throw InputError("command line", "--current-column", axis + "=" + c.current,
                         "axis " + axis + " has a force column too: give one of them");
      }
      c.force_constant_n_per_a = constants.count(axis) ? constants[axis] : every_axis;
      if (!(c.force_constant_n_per_a > 0.0)) {
        throw InputError(
            "command line", "--force-constant", "",
            "axis " + axis + " is given as a current: it needs a force constant in N/A");
      }
    }
    f.axes.push_back(c);
  }
  if (const std::string err = validate(f); !err.empty())
    throw InputError("command line", "log format", "", err);
  // `feedtune simulate` logs carry the encoder's reading as meas_<axis> beside the true
  // position pos_<axis>: identification fits what the machine measured, as it would on a real
  // log (README "Identification"). A hand-made log without meas_ columns reads pos_.
  f.prefer_encoder_column = true;
  return f;
}

RobustLoss robust_loss(const EstimationArguments& a) {
  return a.loss == "huber" ? RobustLoss::kHuber
                           : (a.loss == "cauchy" ? RobustLoss::kCauchy : RobustLoss::kNone);
}

IdentificationLogs read_identification_logs(const EstimationArguments& a, const LogFormat& format) {
  IdentificationLogs logs;
  for (const std::string& path : a.logs) logs.estimation.push_back(read_motion_log(path, format));
  for (const std::string& path : a.validate)
    logs.validation.push_back(read_motion_log(path, format));
  if (a.holdout_fraction > 0.0) {
    std::vector<MotionLog> heads;
    for (const MotionLog& log : logs.estimation) {
      auto [head, tail] = split_log(log, a.holdout_fraction);
      if (head.samples() < format.minimum_samples || tail.samples() < format.minimum_samples) {
        throw InputError(
            log.file, "--holdout-fraction", fmt::format("{}", a.holdout_fraction),
            fmt::format("both parts of the log need at least {} samples", format.minimum_samples));
      }
      heads.push_back(std::move(head));
      logs.validation.push_back(std::move(tail));
    }
    logs.estimation = std::move(heads);
  }
  for (const MotionLog& log : logs.validation) {
    if (log.axes.size() != logs.estimation.front().axes.size())
      throw InputError(log.file, "", "", "its axes differ from the estimation logs'");
  }
  for (std::vector<MotionLog>* list : {&logs.estimation, &logs.validation}) {
    std::vector<MotionLog> screened;
    for (const MotionLog& log : *list) {
      for (MotionLog& p : screen_log(log, a.drop_outliers, format.minimum_samples).pieces)
        screened.push_back(std::move(p));
    }
    *list = std::move(screened);
  }
  return logs;
}

IdentificationOutput identification_output(const EstimationArguments& a, const std::string& suffix,
                                           const std::vector<std::string>& extra_inputs) {
  std::vector<std::string> inputs = a.logs;
  inputs.insert(inputs.end(), a.validate.begin(), a.validate.end());
  inputs.insert(inputs.end(), extra_inputs.begin(), extra_inputs.end());
  IdentificationOutput out{OutputFiles(suffix, inputs, a.force), ""};
  out.files.claim_results(
      a.output, (std::filesystem::path("results") /
                 (std::filesystem::path(a.logs.front()).stem().string() + "_" + suffix + ".json"))
                    .string());
  if (!out.files.results_to_stdout()) {
    const std::filesystem::path results(out.files.results_path());
    out.validation_log =
        (results.parent_path() / (results.stem().string() + "_validation.csv")).string();
    out.files.claim(out.validation_log, "-o (the validation log beside the results)");
  }
  return out;
}

void write_identification_results(const IdentificationOutput& output,
                                  nlohmann::ordered_json results, const ValidationLog& log) {
  const nlohmann::ordered_json provenance = output.files.provenance();
  for (auto it = provenance.begin(); it != provenance.end(); ++it)
    results["context"][it.key()] = *it;
  if (!output.validation_log.empty()) {
    write_file_atomically(output.validation_log, log.csv);
    results["validation_log_file"] =
        std::filesystem::path(output.validation_log).filename().string();
  } else {
    results["validation_log_file"] = nullptr;
  }
  results["validation_log"] = log.description;
  output.files.write_results(results.dump(2) + "\n");
}

void print_written(const IdentificationOutput& output) {
  if (output.files.results_to_stdout()) return;
  fmt::print("validation log (measured and simulated positions) written to {}\n",
             output.validation_log);
  fmt::print("results written to {}\n", output.files.results_path());
}

void print_progress(const std::string& line) { fmt::print(stderr, "{}\n", line); }

int fit_outcome(bool failed, const EstimationArguments& a, const std::string& what) {
  if (!failed) return 0;
  if (a.accept_failed) {
    if (!a.quiet)
      fmt::print(stderr, "the fit FAILED (see above); its {} block is written (--accept-failed)\n",
                 what);
    return 0;
  }
  if (!a.quiet) {
    fmt::print(stderr,
               "the fit FAILED (see above and the results' `reasons`): no {} block written; "
               "--accept-failed writes it anyway (exit {})\n",
               what, kExitFitFailed);
  }
  return kExitFitFailed;
}

}  // namespace feedtune
