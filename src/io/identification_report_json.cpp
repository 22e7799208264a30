#include "io/identification_report_json.h"

#include <ceres/version.h>
#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

namespace feedtune {

using Json = nlohmann::ordered_json;

nlohmann::ordered_json parameter_estimate_json(const ParameterEstimate& p, bool relative) {
  Json j = {{"value", p.value}};
  if (!p.unit.empty()) j["unit"] = p.unit;
  j["standard_error"] = p.standard_error;
  j["standard_error_sandwich"] = p.standard_error_sandwich;
  j["systematic_error"] = p.systematic_error;
  j["standard_error_white"] = p.standard_error_white;
  j["lower"] = p.lower;
  j["upper"] = p.upper;
  if (relative) {
    // A bound relative to a zero estimate means nothing: 0 rather than inf.
    const auto rel = [&](double bound) { return p.value != 0.0 ? bound / p.value - 1.0 : 0.0; };
    j["relative_lower"] = rel(p.lower);
    j["relative_upper"] = rel(p.upper);
  }
  if (p.fixed) j["fixed"] = true;
  return j;
}

nlohmann::ordered_json log_json(const MotionLog& log, const char* role) {
  Json axes = Json::array();
  for (const AxisRecord& a : log.axes) axes.push_back(a.axis);
  return {{"file", log.file},
          {"role", role},
          {"samples", log.samples()},
          {"sample_time_s", log.sample_time_s},
          {"duration_s", log.duration_s()},
          {"axes", axes}};
}

nlohmann::ordered_json log_format_json(const LogFormat& f, const std::vector<MotionLog>& logs) {
  Json axes = Json::array();
  if (!logs.empty()) {
    for (const AxisRecord& r : logs.front().axes) {
      Json a = {{"axis", r.axis}};
      const auto it = std::find_if(f.axes.begin(), f.axes.end(),
                                   [&](const AxisColumns& c) { return c.axis == r.axis; });
      const AxisColumns c = it != f.axes.end() ? *it : AxisColumns{r.axis, "", "", "", 0.0, ""};
      // The column the reader took (meas_ or pos_ when none was named), not a guess at it.
      a["position_column"] = !r.position_column.empty() ? r.position_column
                             : c.position.empty()       ? "pos_" + r.axis
                                                        : c.position;
      if (!c.current.empty()) {
        a["current_column"] = c.current;
        a["force_constant_n_per_a"] = c.force_constant_n_per_a;
      } else {
        a["force_column"] = c.force.empty() ? "force_" + r.axis : c.force;
      }
      if (!c.velocity.empty()) a["velocity_column"] = c.velocity;
      axes.push_back(a);
    }
  }
  Json j = {{"time_column", f.time_column},
            {"seconds_per_time_unit", f.seconds_per_time_unit},
            {"position_unit", to_string(f.position_unit)}};
  if (f.position_unit == PositionUnit::kCounts) j["encoder_resolution_m"] = f.encoder_resolution_m;
  j["interval_tolerance"] = f.interval_tolerance;
  j["minimum_samples"] = f.minimum_samples;
  j["axes"] = axes;
  return j;
}

nlohmann::ordered_json with_ceres_version(nlohmann::ordered_json context) {
  if (context.contains("libraries") && context["libraries"].is_object()) {
    context["libraries"]["ceres"] = CERES_VERSION_STRING;
  } else {
    context["ceres"] = CERES_VERSION_STRING;
  }
  return context;
}

nlohmann::ordered_json solver_report_json(const SolverReport& s) {
  return {{"brief_report", s.brief_report},
          {"termination", to_string(s.termination)},
          {"message", s.message},
          {"converged", s.converged()},
          {"usable", s.usable},
          {"iterations", s.iterations},
          {"initial_cost", s.initial_cost},
          {"final_cost", s.final_cost}};
}

nlohmann::ordered_json whiteness_json(const WhitenessTest& w) {
  return {{"test", "ljung_box"},
          {"lags", w.lags},
          {"lag_stride_samples", w.stride},
          {"samples", w.samples},
          {"q_statistic", w.q_statistic},
          {"p_value", w.p_value},
          {"white_at_5_percent", w.white()},
          {"autocorrelation", w.autocorrelation}};
}

nlohmann::ordered_json covariance_report_json(const CovarianceReport& c,
                                              const std::string& method) {
  Json j = {{"available", c.available},
            {"method", method},
            {"block_length_samples", c.block_length},
            {"blocks", c.blocks},
            {"correlation_length_samples", c.correlation_length},
            {"t_quantile", c.quantile}};
  // NaN (not computed) is written as null.
  j["identifiability"] = c.identifiability;
  j["systematic_component"] = c.systematic_component;
  if (!c.interval_note.empty()) j["interval_note"] = c.interval_note;
  if (!c.message.empty()) j["message"] = c.message;
  return j;
}

nlohmann::ordered_json problems_json(const std::vector<FitProblem>& problems) {
  Json list = Json::array();
  for (const FitProblem& p : problems) {
    list.push_back({{"reason", p.reason}, {"parameters", p.parameters}, {"message", p.message}});
  }
  return list;
}

const char* fit_status(bool failed) { return failed ? "failed" : "ok"; }

ValidationLog make_validation_log(const std::string& estimator, bool held_out,
                                  const std::vector<ValidationSeries>& series, int max_rows) {
  if (max_rows < 2) throw std::invalid_argument("validation log: max_rows must be >= 2");
  ValidationLog out;
  out.csv = "log,axis,t,measured_m,simulated_m,residual_m\n";
  Json entries = Json::array();
  for (const ValidationSeries& s : series) {
    const MotionLog& log = *s.record;
    const auto n = static_cast<std::size_t>(log.samples());
    const std::size_t every = std::max<std::size_t>(
        1, (n + static_cast<std::size_t>(max_rows) - 1) / static_cast<std::size_t>(max_rows));
    Json axes = Json::array();
    std::size_t rows = 0;
    for (const ValidationChannel& c : s.channels) {
      if (c.measured->size() != n || c.simulated->size() != n)
        throw std::logic_error("validation log: the fits do not match the logs");
      const std::vector<double>& measured = *c.measured;
      const std::vector<double>& simulated = *c.simulated;
      axes.push_back(c.axis);
      rows = 0;  // per axis: every axis of a log has the same rows
      const auto row = [&](std::size_t k) {
        out.csv +=
            fmt::format("{},{},{:.12g},{:.12g},{:.12g},{:.12g}\n", s.log, c.axis, log.time_s[k],
                        measured[k], simulated[k], measured[k] - simulated[k]);
        ++rows;
      };
      for (std::size_t k = 0; k < n; k += every) row(k);
      if (n > 0 && (n - 1) % every != 0) row(n - 1);
    }
    entries.push_back({{"log", s.log},
                       {"file", log.file},
                       {"axes", axes},
                       {"samples", n},
                       {"every", every},
                       {"rows", rows}});
  }
  out.description = {{"estimator", estimator},
                     {"held_out", held_out},
                     {"columns", {"log", "axis", "t", "measured_m", "simulated_m", "residual_m"}},
                     {"logs", entries}};
  return out;
}

std::vector<std::size_t> validation_log_indices(std::size_t estimation_logs,
                                                std::size_t validation_logs) {
  std::vector<std::size_t> out;
  const std::size_t first = validation_logs > 0 ? estimation_logs : 0;
  for (std::size_t l = first; l < estimation_logs + validation_logs; ++l) out.push_back(l);
  return out;
}

}  // namespace feedtune
