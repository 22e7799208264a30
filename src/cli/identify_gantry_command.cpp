#include "cli/identify_gantry_command.h"

#include "core/input_error.h"
#include "identification/gantry_identify.h"
#include "identification/solver_logging.h"
#include "io/gantry_identification_json.h"
#include "io/gantry_json.h"
#include "io/log_csv.h"
#include "io/results_json.h"

#include <fmt/format.h>

#include <cmath>

namespace feedtune {

CLI::App* register_identify_gantry(CLI::App& app, IdentifyGantryArguments& a) {
  CLI::App* c = app.add_subcommand(
      "identify-gantry",
      "Identify the gantry's carriage friction and flexure (and optionally its masses) "
      "with 95% intervals from logs");
  a.estimation.substeps = 2;  // the trial files' default
  add_identification_options(
      c, a.estimation, a.format,
      {"gantry", "", " of `feedtune trials --log`, or mapped columns", "identify_gantry"});
  const std::string model_group = "Model";
  c->add_option("--gantry", a.gantry,
                "JSON file with a `gantry` block (a trial file): the geometry, the masses and v_s "
                "of the model (default: the assumed gantry of results/paper001_reproduction.md)")
      ->group(model_group);
  CLI::Option* known = c->add_flag("--masses-known", a.masses_known,
                                   "Hold the masses at the --gantry values (the default)")
                           ->group(model_group);
  CLI::Option* estimated =
      c->add_flag("--estimate-masses", a.estimate_masses, "Also estimate m1, m2, m_ca and m_e")
          ->group(model_group);
  known->excludes(estimated);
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
    if (!e.covariance.interval_note.empty())
      fmt::print("intervals: {}\n", e.covariance.interval_note);
    fmt::print("{}\n", e.solver.brief_report);
    for (const FitProblem& p : e.problems) fmt::print("FAILED ({}): {}\n", p.reason, p.message);
  }
  for (const std::string& n : s.notes) fmt::print("note: {}\n", n);
}

}  // namespace

int run_identify_gantry(const IdentifyGantryArguments& a) {
  const EstimationArguments& e = a.estimation;
  configure_solver_logging(e.quiet);
  const IdentificationOutput output = identification_output(
      e, "identify_gantry",
      a.gantry.empty() ? std::vector<std::string>{} : std::vector<std::string>{a.gantry});
  const LogFormat format =
      log_format(a.format, {kGantryCarriages[0], kGantryCarriages[1], kGantryCarriages[2]});
  GantryIdentificationOptions o;
  if (!a.gantry.empty()) o.known = load_gantry_parameters(a.gantry);
  o.estimate_masses = a.estimate_masses;
  o.substeps = e.substeps;
  apply_estimation_arguments(e, o);
  const auto [estimation, validation] = read_identification_logs(e, format);

  const GantryIdentificationSummary summary = identify_gantry(estimation, validation, o);
  write_identification_results(
      output,
      gantry_identification_results_json(
          summary, estimation, validation, format, o,
          make_context({{"cli11", CLI11_VERSION}, {"threads", o.threads}}), e.accept_failed),
      gantry_validation_log(summary, estimation, validation));
  if (!e.quiet) {
    print_summary(summary, estimation, o);
    print_written(output);
  }
  return fit_outcome(summary.failed(), e, "gantry");
}

}  // namespace feedtune
