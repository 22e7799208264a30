#include "io/frequency_json.h"

#include "io/results_json.h"

#include <cmath>
#include <numbers>

namespace feedtune {

namespace {

// A finite number, or null (no crossing, no value): JSON has no infinity.
nlohmann::ordered_json number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json();
}

nlohmann::ordered_json function_json(const std::vector<Complex>& values) {
  nlohmann::ordered_json magnitude = nlohmann::ordered_json::array(),
                         phase = nlohmann::ordered_json::array(),
                         re = nlohmann::ordered_json::array(), im = nlohmann::ordered_json::array();
  double offset = 0.0, previous = 0.0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    double p = std::arg(values[i]) * 180.0 / std::numbers::pi;
    if (i > 0) {  // unwrapped along frequency, as a Bode plot reads
      if (p + offset - previous > 180.0) offset -= 360.0;
      if (p + offset - previous < -180.0) offset += 360.0;
    }
    p += offset;
    previous = p;
    magnitude.push_back(number(20.0 * std::log10(std::abs(values[i]))));
    phase.push_back(number(p));
    re.push_back(number(values[i].real()));
    im.push_back(number(values[i].imag()));
  }
  return {{"magnitude_db", magnitude}, {"phase_deg", phase}, {"real", re}, {"imag", im}};
}

nlohmann::ordered_json response_json(const LoopResponse& r) {
  return {{"frequency_hz", r.frequency_hz},
          {"process_sensitivity", function_json(r.process_sensitivity)},
          {"sensitivity", function_json(r.sensitivity)},
          {"complementary_sensitivity", function_json(r.complementary)},
          {"open_loop", function_json(r.open_loop)}};
}

nlohmann::ordered_json margins_json(const LoopMargins& m) {
  return {{"gain_margin_db", number(m.gain_margin_db)},
          {"phase_crossover_hz", number(m.phase_crossover_hz)},
          {"gain_reduction_margin_db", number(m.gain_reduction_margin_db)},
          {"reduction_crossover_hz", number(m.reduction_crossover_hz)},
          {"phase_margin_deg", number(m.phase_margin_deg)},
          {"gain_crossover_hz", number(m.gain_crossover_hz)},
          {"modulus_margin", number(m.modulus_margin)},
          {"modulus_frequency_hz", number(m.modulus_frequency_hz)},
          {"bandwidth_hz", number(m.bandwidth_hz)}};
}

}  // namespace

nlohmann::ordered_json frequency_results_json(const Scenario& scenario, const ExcitationOptions& x,
                                              const std::vector<ChannelAnalysis>& analyses,
                                              const nlohmann::ordered_json& context) {
  nlohmann::ordered_json loops = nlohmann::ordered_json::array();
  for (const ChannelAnalysis& a : analyses) {
    const MeasuredResponse& m = a.measured;
    nlohmann::ordered_json measured = {
        {"status", to_string(m.status)},
        {"reason", m.reason},
        {"reversed", m.reversed},
        {"saturated", m.saturated},
        {"velocity_range_m_s", {m.min_velocity_m_s, m.max_velocity_m_s}},
        {"max_applied_force_n", m.max_applied_force_n},
        {"margins", margins_json(a.measured_margins)},
        {"response", response_json(m.response)}};
    nlohmann::ordered_json analytic = {{"available", a.analytic.available},
                                       {"reason", a.analytic.reason}};
    if (a.analytic.available) {
      // Margins of an unstable closed loop are read off a response that does not exist.
      analytic["closed_loop_stable"] = a.analytic.closed_loop_stable;
      analytic["spectral_radius"] = a.analytic.spectral_radius;
      analytic["margins"] = margins_json(a.analytic_margins);
      analytic["response"] = response_json(a.analytic.response);
    }
    const LearningResponse& l = a.learning;
    nlohmann::ordered_json learning = {{"available", l.available}, {"reason", l.reason}};
    if (l.available) {
      nlohmann::ordered_json residual = nlohmann::ordered_json::array();
      for (const double v : l.residual) residual.push_back(number(v));
      learning["monotonic"] = l.monotonic;
      learning["max_factor"] = number(l.max_factor);
      learning["max_factor_hz"] = number(l.max_factor_hz);
      learning["coupled_max_factor"] = number(l.coupled_max_factor);
      learning["frequency_hz"] = l.frequency_hz;
      learning["factor"] = function_json(l.factor);
      learning["residual"] = residual;
    }
    loops.push_back({{"controller", a.controller},
                     {"type", a.type},
                     {"channel", a.channel},
                     {"measured", measured},
                     {"analytic", analytic},
                     {"learning", learning}});
  }
  return {{"schema_version", kResultsSchemaVersion},
          {"kind", "frequency"},
          {"context", context},
          {"scenario",
           {{"name", scenario.name},
            {"description", scenario.description},
            {"plant", scenario.truth->model()},
            {"sample_time_s", scenario.options.sample_time_s},
            {"computation_delay", scenario.options.actuator.computation_delay}}},
          {"excitation",
           {{"kind", "multisine on the command (Schroeder phases)"},
            {"amplitude_rms_n", x.amplitude_n},
            {"operating_velocity_m_s", x.velocity_m_s},
            {"operating_position_m", operating_position_m(x, scenario.options.sample_time_s)},
            {"period_samples", x.period_samples},
            {"settle_periods", x.settle_periods},
            {"periods", x.periods},
            {"lines", excitation_harmonics(x, scenario.options.sample_time_s).size()},
            {"min_hz", x.min_hz},
            {"max_hz", x.max_hz > 0.0 ? x.max_hz : 0.4 / scenario.options.sample_time_s}}},
          {"loops", loops}};
}

}  // namespace feedtune
