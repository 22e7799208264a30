#include "cli/identify_gantry_command.h"

#include "core/input_error.h"
#include "identification/gantry_identify.h"
#include "io/gantry_identification_json.h"
#include "io/gantry_json.h"
#include "io/log_csv.h"
#include "io/results_json.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>

namespace feedtune {

CLI::App* register_identify_gantry(CLI::App& app, IdentifyGantryArguments& a) {
  CLI::App* c = app.add_subcommand(
      "identify-gantry",
      "Identify the gantry's carriage friction and flexure (and optionally its masses) "
      "with 95% intervals from `trials --log` logs");
  c->add_option("logs", a.logs, "Estimation logs (CSV of `feedtune trials --log`), fitted jointly")
      ->required();
  c->add_option("-o,--output", a.output,
                "Results JSON (default results/<first log stem>_identify_gantry.json)");
  c->add_option("--validate", a.validate,
                "Held-out logs: fit percentage only, not used to estimate");
  c->add_option("--holdout-fraction", a.holdout_fraction,
                "Also hold out this fraction at the end of each estimation log for validation")
      ->check(CLI::Range(0.0, 0.9));
  c->add_option("--estimator", a.estimator,
                "Estimator of the gantry block: simulation (multiple shooting, started from "
                "equation error) or "
                "equation (equation error only)")
      ->check(CLI::IsMember({"simulation", "equation"}));
  c->add_option("--gantry", a.gantry,
                "JSON file with a `gantry` block (a trial file): the geometry, the masses and v_s "
                "of the model "
                "(default: the notes' assumptions)");
  CLI::Option* known = c->add_flag("--masses-known", a.masses_known,
                                   "Hold the masses at the --gantry values (the default)");
  CLI::Option* estimated =
      c->add_flag("--estimate-masses", a.estimate_masses, "Also estimate m1, m2, m_ca and m_e");
  known->excludes(estimated);
  c->add_option("--interval-tolerance", a.interval_tolerance,
                "Accepted relative jitter of the sample interval")
      ->check(CLI::Range(1e-9, 0.49));
  c->add_option("--min-samples", a.minimum_samples, "Shorter logs are rejected")
      ->check(CLI::Range(3, 1 << 30));

  const std::string model_group = "Estimators";
  c->add_option("--filter-hz", a.filter_hz,
                "Zero-phase low-pass of the equation error's derivatives [Hz]")
      ->check(CLI::PositiveNumber)
      ->group(model_group);
  c->add_option("--min-speed", a.min_speed,
                "Equation error leaves out each carriage's stretches slower than this [m/s]")
      ->check(CLI::NonNegativeNumber)
      ->group(model_group);
  c->add_option("--segment", a.segment_s, "Multiple-shooting segment length [s]")
      ->check(CLI::PositiveNumber)
      ->group(model_group);
  c->add_option("--substeps", a.substeps, "RK4 steps per sample (the trial file's substeps)")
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

void print_summary(const GantryIdentificationSummary& s, const std::vector<MotionLog>& estimation,
                   const GantryIdentificationOptions& o) {
  int samples = 0;
  for (const MotionLog& l : estimation) samples += l.samples();
  fmt::print(
      "identify-gantry: {} log(s), {} samples ({:.4g} s at {:.4g} kHz in the first), masses {}\n",
      estimation.size(), samples, estimation.front().duration_s(),
      1e-3 / estimation.front().sample_time_s, o.estimate_masses ? "estimated" : "known");
  for (const GantryEstimatorResult& e : s.estimators) {
    fmt::print("\n{}{} ({:.3g} s)\n", to_string(e.estimator),
               &e == &s.result() ? ", the gantry block" : "", e.wall_time_s);
    fmt::print("{:<26} {:>14} {:>30} {:>10}\n", "parameter", "estimate",
               fmt::format("{:g}% interval", 100.0 * o.confidence), "+-%");
    for (const ParameterEstimate& p : e.parameters) {
      fmt::print("{:<26} {:>14.7g} {:>30} {:>10.3g}{}\n", p.name, p.value,
                 fmt::format("[{:.7g}, {:.7g}]", p.lower, p.upper),
                 100.0 * 0.5 * (p.upper - p.lower) / p.value,
                 p.fixed ? "  (at its lower bound)" : "");
    }
    for (const GantryLogFit& f : e.fits) {
      fmt::print(
          "fit x1 {:.6g}%, x2 {:.6g}%, y {:.6g}%, twist x1-x2 {:.4g}% ({} {}), rms twist error "
          "{:.3g} um\n",
          f.fit_percent[0], f.fit_percent[1], f.fit_percent[2], f.fit_percent[3],
          f.held_out ? "held out:" : "estimation data:", f.file, f.rms_error_m[3] * 1e6);
    }
    const double unit = e.residual_unit == "m" ? 1e6 : 1.0;
    for (std::size_t c = 0; c < 3; ++c) {
      const WhitenessTest& w = e.whiteness[c];
      fmt::print("residual {:<2} rms {:.4g} {}, Ljung-Box Q({}) = {:.4g}, p = {:.3g}{}\n",
                 kGantryCarriages[c], e.residual_rms[c] * unit, e.residual_unit == "m" ? "um" : "N",
                 w.lags, w.q_statistic, w.p_value, w.white() ? " (white)" : " (not white)");
    }
    fmt::print("{}\n", e.covariance.available
                           ? fmt::format("intervals from {} blocks of {} samples",
                                         e.covariance.blocks, e.covariance.block_length)
                           : "no intervals: " + e.covariance.message);
    fmt::print("{}\n", e.solver.brief_report);
  }
  for (const std::string& n : s.notes) fmt::print("note: {}\n", n);
}

}  // namespace

int run_identify_gantry(const IdentifyGantryArguments& a) {
  LogFormat format = gantry_log_format();
  format.interval_tolerance = a.interval_tolerance;
  format.minimum_samples = a.minimum_samples;
  GantryIdentificationOptions o;
  if (!a.gantry.empty()) o.known = load_gantry_parameters(a.gantry);
  o.estimate_masses = a.estimate_masses;
  o.estimator = a.estimator == "equation" ? Estimator::kEquationError : Estimator::kSimulationError;
  o.substeps = a.substeps;
  o.filter_cutoff_hz = a.filter_hz;
  o.min_speed_m_per_s = a.min_speed;
  o.segment_s = a.segment_s;
  o.continuity_weight = a.continuity_weight;
  o.simulation_error_iterations = a.max_iterations;
  o.confidence = a.confidence;
  o.threads = a.threads;
  if (const std::string err = validate(o); !err.empty())
    throw InputError("command line", "options", "", err);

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
  const std::string output =
      a.output.empty()
          ? (std::filesystem::path("results") /
             (std::filesystem::path(a.logs.front()).stem().string() + "_identify_gantry.json"))
                .string()
          : a.output;

  const GantryIdentificationSummary summary = identify_gantry(estimation, validation, o);
  const nlohmann::ordered_json results = gantry_identification_results_json(
      summary, estimation, validation, format, o,
      make_context({{"cli11", CLI11_VERSION}, {"threads", a.threads}}));
  write_file_atomically(output, results.dump(2) + "\n");
  if (!a.quiet) {
    print_summary(summary, estimation, o);
    fmt::print("results written to {}\n", output);
  }
  return 0;
}

}  // namespace feedtune
