#include "cli/frequency_command.h"

#include "cli/command_support.h"
#include "core/input_error.h"
#include "io/frequency_json.h"
#include "io/scenario_json.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>

namespace feedtune {

namespace {

// A dense grid for the analytic response: 400 points, log-spaced, up to just below Nyquist.
std::vector<double> analytic_grid(double min_hz, double sample_time_s) {
  const double top = 0.499 / sample_time_s;
  std::vector<double> f;
  for (int i = 0; i < 400; ++i) f.push_back(min_hz * std::pow(top / min_hz, i / 399.0));
  return f;
}

std::string margin_text(const LoopMargins& m) {
  const auto show = [](double v, const char* unit) {
    return std::isfinite(v) ? fmt::format("{:.3g}{}", v, unit) : std::string("none");
  };
  std::string text = fmt::format("GM {} PM {} MM {} BW {}", show(m.gain_margin_db, " dB"),
                                 show(m.phase_margin_deg, " deg"), show(m.modulus_margin, ""),
                                 show(m.bandwidth_hz, " Hz"));
  if (std::isfinite(m.gain_reduction_margin_db))
    text += fmt::format(" (gain may fall {:.3g} dB)", m.gain_reduction_margin_db);
  return text;
}

}  // namespace

CLI::App* register_frequency(CLI::App& app, FrequencyArguments& args) {
  CLI::App* c = app.add_subcommand(
      "frequency", "Closed-loop frequency response of every controller (Bode, margins)");
  c->add_option("scenario", args.scenario,
                "Scenario JSON file (its plant, sensor, actuator and controllers)")
      ->required();
  add_output_option(c, args.output, "results/<scenario name>_frequency.json");
  ExcitationOptions& x = args.excitation;
  c->add_option("--velocity", x.velocity_m_s,
                "Operating point: every channel's constant velocity [m/s] (0: at rest)")
      ->check(CLI::Range(-10.0, 10.0));
  c->add_option("--amplitude", x.amplitude_n, "RMS of the multisine added to the command [N]")
      ->check(positive_number());
  c->add_option("--lines", x.lines, "Excited frequencies (log-spaced harmonics)")
      ->check(CLI::Range(1, 1000));
  c->add_option("--period-samples", x.period_samples,
                "Samples in one multisine period (frequency resolution)")
      ->check(CLI::Range(16, 1 << 22));
  c->add_option("--periods", x.periods, "Periods analysed")->check(CLI::Range(1, 1000));
  c->add_option("--settle-periods", x.settle_periods, "Periods simulated before the analysis")
      ->check(CLI::Range(0, 1000));
  c->add_option("--min-hz", x.min_hz, "Lowest excited frequency [Hz]")->check(positive_number());
  c->add_option("--max-hz", x.max_hz, "Highest excited frequency [Hz] (0: 40% of the sample rate)")
      ->check(non_negative_number());
  add_force_flag(c, args.force);
  c->add_flag("-q,--quiet", args.quiet, "Print nothing on success");
  return c;
}

int run_frequency(const FrequencyArguments& args) {
  const Scenario scenario = load_scenario(args.scenario);
  const ExcitationOptions& x = args.excitation;
  if (excitation_harmonics(x, scenario.options.sample_time_s).empty()) {
    throw InputError(
        "command line", "--min-hz", fmt::format("{}", x.min_hz),
        fmt::format(
            "no harmonic of the period ({:.4g} Hz) lies between --min-hz and --max-hz below 40% of "
            "the sample rate: lengthen --period-samples or widen the band",
            1.0 / (x.period_samples * scenario.options.sample_time_s)));
  }
  OutputFiles out("frequency", {args.scenario}, args.force);
  out.claim_results(args.output, default_results_path(scenario.name, "frequency"));
  // The gantry's linearisation holds where the measurement has the machine (mid-analysis).
  const double position = operating_position_m(x, scenario.options.sample_time_s);
  std::vector<ChannelAnalysis> analyses;
  for (const ScenarioController& c : scenario.controllers) {
    for (int channel = 0; channel < scenario.truth->channels(); ++channel) {
      ChannelAnalysis a;
      a.controller = c.name;
      a.type = c.controller->type();
      a.channel = scenario.truth->channel_name(channel);
      a.measured = measure_response(scenario, c, channel, x);
      a.measured_margins = loop_margins(a.measured.response);
      a.analytic =
          analytic_response(scenario, *c.controller, channel, x.velocity_m_s,
                            analytic_grid(x.min_hz, scenario.options.sample_time_s), position);
      if (a.analytic.available) a.analytic_margins = loop_margins(a.analytic.response);
      a.learning =
          learning_response(scenario, c, channel, x.velocity_m_s,
                            analytic_grid(x.min_hz, scenario.options.sample_time_s), position);
      analyses.push_back(std::move(a));
    }
  }
  out.write_results(frequency_results_json(scenario, x, analyses, command_context(out)).dump(2) +
                    "\n");
  if (!args.quiet) {
    fmt::print("frequency response of {} ({} lines, {:.4g} N RMS at {:.4g} m/s)\n", scenario.name,
               excitation_harmonics(x, scenario.options.sample_time_s).size(), x.amplitude_n,
               x.velocity_m_s);
    for (const ChannelAnalysis& a : analyses) {
      fmt::print("{:<14} {:<3} measured: {}{}\n", a.controller, a.channel,
                 a.measured.status == RunStatus::kCompleted ? margin_text(a.measured_margins)
                                                            : to_string(a.measured.status),
                 a.measured.reason.empty() ? "" : " (" + a.measured.reason + ")");
      const std::string analytic =
          !a.analytic.available ? a.analytic.reason
          : a.analytic.closed_loop_stable
              ? margin_text(a.analytic_margins)
              : fmt::format("UNSTABLE closed loop (largest pole {:.4g}): margins meaningless",
                            a.analytic.spectral_radius);
      fmt::print("{:<14} {:<3} analytic: {}\n", "", "", analytic);
      if (a.learning.available) {
        // Coupled channels (the gantry) learn at once: their joint map decides convergence.
        const std::string coupled =
            a.learning.coupled_max_factor != a.learning.max_factor
                ? fmt::format(", all channels at once {:.3g}", a.learning.coupled_max_factor)
                : "";
        fmt::print("{:<14} {:<3} learning: largest per-trial factor {:.3g} at {:.4g} Hz{} ({})\n",
                   "", "", a.learning.max_factor, a.learning.max_factor_hz, coupled,
                   a.learning.monotonic ? "converges monotonically"
                                        : "not monotonic: errors there grow over trials");
      }
    }
    if (!out.results_to_stdout()) fmt::print("results written to {}\n", out.results_path());
  }
  return 0;
}

}  // namespace feedtune
