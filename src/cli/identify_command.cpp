#include "cli/identify_command.h"

#include "core/input_error.h"
#include "identification/identify.h"
#include "io/identification_json.h"
#include "io/log_csv.h"
#include "io/results_json.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <map>

namespace feedtune {

CLI::App* register_identify(CLI::App& app, IdentifyArguments& a) {
  CLI::App* c = app.add_subcommand("identify",
                                   "Identify plant parameters (mass, viscous and Coulomb friction, "
                                   "bias) with 95% intervals from logs");
  c->add_option("logs", a.logs, "Estimation logs (CSV), fitted jointly")->required();
  c->add_option("-o,--output", a.output,
                "Results JSON (default results/<first log stem>_identify.json); the validation "
                "log, measured and simulated positions, goes beside it as <stem>_validation.csv");
  c->add_option("--validate", a.validate,
                "Held-out logs: fit percentage only, not used to estimate");
  c->add_option("--holdout-fraction", a.holdout_fraction,
                "Also hold out this fraction at the end of each estimation log for validation")
      ->check(CLI::Range(0.0, 0.9));
  c->add_option("--estimator", a.estimator,
                "Estimator of the plant block: simulation (multiple shooting, started from "
                "equation error) or "
                "equation (equation error only)")
      ->check(CLI::IsMember({"simulation", "equation"}));

  const std::string format_group = "Log format";
  c->add_option("--axes", a.axes,
                "Axis names to identify (default: x and y where pos_x, pos_y exist)")
      ->delimiter(',')
      ->group(format_group);
  c->add_option("--time-column", a.time_column, "Time column")->group(format_group);
  c->add_option("--time-unit", a.time_unit, "Unit of the time column")
      ->check(CLI::IsMember({"s", "ms", "us"}))
      ->group(format_group);
  c->add_option("--position-unit", a.position_unit,
                "Unit of the position columns (and velocity per second)")
      ->check(CLI::IsMember({"m", "mm", "um", "counts"}))
      ->group(format_group);
  c->add_option("--encoder-resolution", a.encoder_resolution_m,
                "Metres per encoder count (with --position-unit counts)")
      ->check(CLI::PositiveNumber)
      ->group(format_group);
  c->add_option("--position-column", a.position_columns, "AXIS=COLUMN (default pos_AXIS)")
      ->group(format_group);
  c->add_option("--force-column", a.force_columns,
                "AXIS=COLUMN, applied force in N (default force_AXIS)")
      ->group(format_group);
  c->add_option("--current-column", a.current_columns,
                "AXIS=COLUMN, motor current in A instead of a force")
      ->group(format_group);
  c->add_option("--force-constant", a.force_constants,
                "AXIS=N_PER_A, or one N_PER_A for every axis (with currents)")
      ->group(format_group);
  c->add_option("--velocity-column", a.velocity_columns,
                "AXIS=COLUMN, a measured velocity for the equation error (never read unless named)")
      ->group(format_group);
  c->add_option("--interval-tolerance", a.interval_tolerance,
                "Accepted relative jitter of the sample interval")
      ->check(CLI::Range(1e-9, 0.49))
      ->group(format_group);
  c->add_option("--min-samples", a.minimum_samples, "Shorter logs are rejected")
      ->check(CLI::Range(3, 1 << 30))
      ->group(format_group);

  const std::string model_group = "Model and estimators";
  c->add_option(
       "--friction-velocity-scale", a.friction_velocity_scale,
       "v_s of the smooth Coulomb friction L tanh(v / v_s) [m/s], fixed (the simulator's default)")
      ->check(CLI::PositiveNumber)
      ->group(model_group);
  c->add_flag("--sign-friction", a.sign_friction,
              "Fit with the literal sgn(v) Coulomb friction instead")
      ->group(model_group);
  c->add_flag("--stribeck", a.stribeck, "Also fit a Stribeck term S exp(-(v/v_st)^2) f(v)")
      ->group(model_group);
  c->add_option("--stribeck-velocity", a.stribeck_velocity, "v_st [m/s], fixed")
      ->check(CLI::PositiveNumber)
      ->group(model_group);
  c->add_option("--loss", a.loss, "Robust loss for logs with outliers")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}))
      ->group(model_group);
  c->add_option("--loss-threshold", a.loss_threshold,
                "Robust loss threshold in robust noise scales (default 1.345 Huber, 2.385 Cauchy)")
      ->check(CLI::PositiveNumber)
      ->group(model_group);
  c->add_option("--filter-hz", a.filter_hz,
                "Zero-phase low-pass of the equation error's derivatives [Hz]")
      ->check(CLI::PositiveNumber)
      ->group(model_group);
  c->add_option("--min-speed", a.min_speed,
                "Equation error leaves out stretches slower than this [m/s]")
      ->check(CLI::NonNegativeNumber)
      ->group(model_group);
  c->add_option("--segment", a.segment_s, "Multiple-shooting segment length [s]")
      ->check(CLI::PositiveNumber)
      ->group(model_group);
  c->add_option("--substeps", a.substeps, "RK4 steps per sample in the simulation error")
      ->check(CLI::Range(1, 64))
      ->group(model_group);
  c->add_option("--continuity-weight", a.continuity_weight,
                "Multiple-shooting defect weight (noise scales)")
      ->check(CLI::PositiveNumber)
      ->group(model_group);
  c->add_option("--max-iterations", a.max_iterations,
                "Ceres iteration limit of the simulation error")
      ->check(CLI::Range(1, 10000))
      ->group(model_group);
  c->add_option("--confidence", a.confidence, "Confidence level of the intervals")
      ->check(CLI::Range(0.5, 0.9999))
      ->group(model_group);
  c->add_option("--threads", a.threads, "Ceres threads")->check(CLI::Range(1, 256));
  c->add_flag("-q,--quiet", a.quiet, "Print nothing on success");
  return c;
}

namespace {

/// "AXIS=VALUE" pairs of a repeated option, in order.
std::vector<std::pair<std::string, std::string>> pairs(const std::vector<std::string>& values,
                                                       const std::string& option) {
  std::vector<std::pair<std::string, std::string>> out;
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

LogFormat log_format(const IdentifyArguments& a) {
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

  // Axis names: --axes, else those the mappings name, else the reader's default (x, y).
  std::vector<std::string> axes = a.axes;
  const auto position = pairs(a.position_columns, "--position-column");
  const auto force = pairs(a.force_columns, "--force-column");
  const auto current = pairs(a.current_columns, "--current-column");
  const auto velocity = pairs(a.velocity_columns, "--velocity-column");
  if (axes.empty()) {
    for (const auto* list : {&position, &force, &current, &velocity}) {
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
  const auto check_axis = [&](const std::vector<std::pair<std::string, std::string>>& list,
                              const char* option) {
    for (const auto& [axis, column] : list) {
      if (std::find(axes.begin(), axes.end(), axis) == axes.end()) {
        throw InputError("command line", option, axis + "=" + column,
                         "names an axis not in --axes");
      }
    }
  };
  check_axis(position, "--position-column");
  check_axis(force, "--force-column");
  check_axis(current, "--current-column");
  check_axis(velocity, "--velocity-column");
  for (const std::string& axis : axes) {
    AxisColumns c;
    c.axis = axis;
    const auto find = [&](const std::vector<std::pair<std::string, std::string>>& list) {
      for (const auto& [name, column] : list) {
        if (name == axis) return column;
      }
      return std::string();
    };
    c.position = find(position);
    c.force = find(force);
    c.current = find(current);
    c.velocity = find(velocity);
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
  return f;
}

IdentificationOptions identification_options(const IdentifyArguments& a, bool velocity) {
  IdentificationOptions o;
  o.model.friction.shape = a.sign_friction ? FrictionShape::kSign : FrictionShape::kSmooth;
  o.model.friction.velocity_scale = a.friction_velocity_scale;
  o.model.stribeck = a.stribeck;
  o.model.stribeck_velocity_m_per_s = a.stribeck_velocity;
  o.model.substeps = a.substeps;
  o.estimator = a.estimator == "equation" ? Estimator::kEquationError : Estimator::kSimulationError;
  o.loss = a.loss == "huber" ? RobustLoss::kHuber
                             : (a.loss == "cauchy" ? RobustLoss::kCauchy : RobustLoss::kNone);
  o.loss_threshold = a.loss_threshold;
  o.filter_cutoff_hz = a.filter_hz;
  o.min_speed_m_per_s = a.min_speed;
  o.use_velocity = velocity;
  o.segment_s = a.segment_s;
  o.continuity_weight = a.continuity_weight;
  o.simulation_error_iterations = a.max_iterations;
  o.confidence = a.confidence;
  o.threads = a.threads;
  if (const std::string err = validate(o); !err.empty())
    throw InputError("command line", "options", "", err);
  return o;
}

void print_summary(const IdentificationSummary& s, const std::vector<MotionLog>& estimation,
                   const IdentificationOptions& o) {
  const MotionLog& first = estimation.front();
  int samples = 0;
  for (const MotionLog& l : estimation) samples += l.samples();
  fmt::print("identify: {} log(s), {} samples ({:.4g} s at {:.4g} kHz in the first), axes",
             estimation.size(), samples, first.duration_s(), 1e-3 / first.sample_time_s);
  for (const AxisRecord& a : first.axes) fmt::print(" {}", a.axis);
  fmt::print("\nmodel: m q'' + c q' + L f(q'){} + d = tau, f(v) = {}\n",
             o.model.stribeck
                 ? fmt::format(" + S exp(-(q'/{:g})^2) f(q')", o.model.stribeck_velocity_m_per_s)
                 : "",
             o.model.friction.shape == FrictionShape::kSign
                 ? std::string("sgn(v)")
                 : fmt::format("tanh(v / {:g} m/s), v_s fixed", o.model.friction.velocity_scale));
  for (const EstimatorResult& e : s.estimators) {
    const bool selected = &e == &s.result();
    fmt::print("\n{}{} ({:.3g} s)\n", to_string(e.estimator), selected ? ", the plant block" : "",
               e.wall_time_s);
    fmt::print("{:<4} {:<18} {:>14} {:>30} {:>10}\n", "axis", "parameter", "estimate",
               fmt::format("{:g}% interval", 100.0 * o.confidence), "+-%");
    for (const AxisIdentification& a : e.axes) {
      for (std::size_t i = 0; i < a.parameters.size(); ++i) {
        const ParameterEstimate& p = a.parameters[i];
        const double rel =
            p.value != 0.0 ? 100.0 * 0.5 * (p.upper - p.lower) / std::abs(p.value) : 0.0;
        fmt::print("{:<4} {:<18} {:>14.7g} {:>30} {:>10.3g}{}\n", i == 0 ? a.axis : "", p.name,
                   p.value, fmt::format("[{:.7g}, {:.7g}]", p.lower, p.upper), rel,
                   p.fixed ? "  (held at 0)" : "");
      }
      for (const LogFit& f : a.fits) {
        fmt::print("{:<4} fit {:.6g}% ({} {}), rms error {:.4g} um\n", "", f.fit_percent,
                   f.held_out ? "held out:" : "estimation data:", f.file, f.rms_error_m * 1e6);
      }
      const double scale = a.residual_unit == "m" ? 1e6 : 1.0;
      fmt::print("{:<4} residual rms {:.4g} {}, Ljung-Box Q({}) = {:.4g}, p = {:.3g}{}; {}\n", "",
                 a.residual_rms * scale, a.residual_unit == "m" ? "um" : "N", a.whiteness.lags,
                 a.whiteness.q_statistic, a.whiteness.p_value,
                 a.whiteness.white() ? " (white)" : " (not white)",
                 a.covariance.available
                     ? fmt::format("intervals from {} blocks of {} samples", a.covariance.blocks,
                                   a.covariance.block_length)
                     : "no intervals: " + a.covariance.message);
      fmt::print("{:<4} {}\n", "", a.solver.brief_report);
    }
  }
  for (const std::string& n : s.notes) fmt::print("note: {}\n", n);
}

/// The validation log must not overwrite a log being read.
void check_not_an_input(const std::string& validation_log_path, const std::string& log_path) {
  std::error_code ec;
  if (std::filesystem::equivalent(validation_log_path, log_path, ec)) {
    throw InputError("command line", "-o", validation_log_path,
                     fmt::format("the validation log written beside the results would overwrite "
                                 "the input log {}: choose another -o",
                                 log_path));
  }
}

}  // namespace

int run_identify(const IdentifyArguments& a) {
  const std::string output =
      a.output.empty()
          ? (std::filesystem::path("results") /
             (std::filesystem::path(a.logs.front()).stem().string() + "_identify.json"))
                .string()
          : a.output;
  // The validation log sits beside the results file: <output stem>_validation.csv.
  const std::filesystem::path output_path(output);
  const std::string validation_log_path =
      (output_path.parent_path() / (output_path.stem().string() + "_validation.csv")).string();
  for (const std::string& path : a.logs) check_not_an_input(validation_log_path, path);
  for (const std::string& path : a.validate) check_not_an_input(validation_log_path, path);

  const LogFormat format = log_format(a);
  bool velocity = false;
  for (const AxisColumns& c : format.axes) velocity = velocity || !c.velocity.empty();
  const IdentificationOptions options = identification_options(a, velocity);

  std::vector<MotionLog> estimation, validation;
  for (const std::string& path : a.logs) estimation.push_back(read_motion_log(path, format));
  for (const std::string& path : a.validate) validation.push_back(read_motion_log(path, format));
  if (a.holdout_fraction > 0.0) {
    std::vector<MotionLog> heads;
    for (const MotionLog& log : estimation) {
      auto [head, tail] = split_log(log, a.holdout_fraction);
      if (head.samples() < format.minimum_samples || tail.samples() < format.minimum_samples) {
        throw InputError(
            log.file, "--holdout-fraction", fmt::format("{}", a.holdout_fraction),
            fmt::format("both parts of the log need at least {} samples", format.minimum_samples));
      }
      heads.push_back(std::move(head));
      validation.push_back(std::move(tail));
    }
    estimation = std::move(heads);
  }
  for (const MotionLog& log : validation) {
    if (log.axes.size() != estimation.front().axes.size()) {
      throw InputError(log.file, "", "", "its axes differ from the estimation logs'");
    }
  }

  const IdentificationSummary summary = identify(estimation, validation, options);
  const nlohmann::ordered_json context =
      make_context({{"cli11", CLI11_VERSION}, {"threads", a.threads}});
  nlohmann::ordered_json results =
      identification_results_json(summary, estimation, validation, format, options, context);
  // The validation log first, so the results never name a file that is not there yet; the
  // results name it relative to their own folder (reports find it there).
  const ValidationLog vlog = validation_log(summary, estimation, validation);
  write_file_atomically(validation_log_path, vlog.csv);
  results["validation_log_file"] = std::filesystem::path(validation_log_path).filename().string();
  results["validation_log"] = vlog.description;
  write_file_atomically(output, results.dump(2) + "\n");
  if (!a.quiet) {
    print_summary(summary, estimation, options);
    fmt::print("validation log (measured and simulated positions) written to {}\n",
               validation_log_path);
    fmt::print("results written to {}\n", output);
  }
  return 0;
}

}  // namespace feedtune
