#include "cli/identify_command.h"

#include "cli/command_support.h"
#include "core/input_error.h"
#include "identification/identify.h"
#include "identification/solver_logging.h"
#include "io/identification_json.h"
#include "io/log_csv.h"
#include "io/results_json.h"

#include <fmt/format.h>

#include <cmath>

namespace feedtune {

CLI::App* register_identify(CLI::App& app, IdentifyArguments& a) {
  CLI::App* c = app.add_subcommand("identify",
                                   "Identify plant parameters (mass, viscous and Coulomb friction, "
                                   "bias) with 95% intervals from logs");
  add_identification_options(
      c, a.estimation, a.format,
      {"plant", "default: x and y where pos_x, pos_y exist", "", "identify"});
  const std::string model_group = "Model";
  c->add_option(
       "--friction-velocity-scale", a.friction_velocity_scale,
       "v_s of the smooth Coulomb friction L tanh(v / v_s) [m/s], fixed (the simulator's default)")
      ->check(positive_number())
      ->group(model_group);
  c->add_flag("--sign-friction", a.sign_friction,
              "Fit with the literal sgn(v) Coulomb friction instead")
      ->group(model_group);
  c->add_flag("--stribeck", a.stribeck, "Also fit a Stribeck term S exp(-(v/v_st)^2) f(v)")
      ->group(model_group);
  c->add_option("--stribeck-velocity", a.stribeck_velocity, "v_st [m/s], fixed")
      ->check(positive_number())
      ->group(model_group);
  return c;
}

namespace {

IdentificationOptions identification_options(const IdentifyArguments& a, bool velocity) {
  const EstimationArguments& e = a.estimation;
  IdentificationOptions o;
  o.model.friction.shape = a.sign_friction ? FrictionShape::kSign : FrictionShape::kSmooth;
  o.model.friction.velocity_scale = a.friction_velocity_scale;
  o.model.stribeck = a.stribeck;
  o.model.stribeck_velocity_m_per_s = a.stribeck_velocity;
  o.model.substeps = e.substeps;
  o.use_velocity = velocity;
  apply_estimation_arguments(e, o);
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
      if (!a.covariance.interval_note.empty())
        fmt::print("{:<4} intervals: {}\n", "", a.covariance.interval_note);
      fmt::print("{:<4} {}\n", "", a.solver.brief_report);
      for (const FitProblem& p : a.problems)
        fmt::print("{:<4} FAILED ({}): {}\n", "", p.reason, p.message);
    }
  }
  for (const std::string& n : s.notes) fmt::print("note: {}\n", n);
}

}  // namespace

int run_identify(const IdentifyArguments& a) {
  configure_solver_logging(a.estimation.quiet);
  const IdentificationOutput output = identification_output(a.estimation, "identify");
  const LogFormat format = log_format(a.format);
  bool velocity = false;
  for (const AxisColumns& c : format.axes) velocity = velocity || !c.velocity.empty();
  const IdentificationOptions options = identification_options(a, velocity);
  const auto [estimation, validation] = read_identification_logs(a.estimation, format);

  const IdentificationSummary summary = identify(estimation, validation, options);
  const nlohmann::ordered_json context =
      make_context({{"cli11", CLI11_VERSION}, {"threads", options.threads}});
  write_identification_results(
      output,
      identification_results_json(summary, estimation, validation, format, options, context,
                                  a.estimation.accept_failed),
      validation_log(summary, estimation, validation));
  if (!a.estimation.quiet) {
    print_summary(summary, estimation, options);
    print_written(output);
  }
  return fit_outcome(summary.failed(), a.estimation, "plant");
}

}  // namespace feedtune
