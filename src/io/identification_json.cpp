#include "io/identification_json.h"

#include "io/identification_report_json.h"
#include "io/results_json.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace feedtune {

namespace {

using Json = nlohmann::ordered_json;

/// A parameter_mismatch entry must stay > -1 (the parameter stays positive).
constexpr double kMismatchFloor = -0.999;

const char* friction_shape_name(FrictionShape shape) {
  return shape == FrictionShape::kSign ? "sign" : "smooth";
}

Json friction_json(const FrictionModel& f) {
  Json j = {{"shape", friction_shape_name(f.shape)}};
  if (f.shape == FrictionShape::kSmooth) j["velocity_scale_m_per_s"] = f.velocity_scale;
  return j;
}

double relative(double bound, double value) { return value != 0.0 ? bound / value - 1.0 : 0.0; }

Json axis_json(const AxisIdentification& a) {
  Json params = Json::object();
  Json names = Json::array();
  for (const ParameterEstimate& p : a.parameters) {
    // The bias can be either sign: bounds relative to it mean nothing.
    params[p.name] = parameter_estimate_json(p, p.name != "bias_n");
    names.push_back(p.name);
  }
  Json fits = Json::array();
  for (const LogFit& f : a.fits) {
    fits.push_back({{"file", f.file},
                    {"held_out", f.held_out},
                    {"samples", f.samples},
                    {"fit_percent", f.fit_percent},
                    {"rms_error_um", f.rms_error_m * 1e6}});
  }
  const CovarianceReport& c = a.covariance;
  return {{"axis", a.axis},
          {"status", fit_status(a.failed())},
          {"reasons", problems_json(a.problems)},
          {"parameters", params},
          {"correlation", {{"parameters", names}, {"matrix", c.correlation}}},
          {"covariance", covariance_report_json(c, "batch-means sandwich from Ceres' covariance")},
          {"fit", fits},
          {"residual",
           {{"unit", a.residual_unit},
            {"rms", a.residual_rms},
            {"noise_scale", a.noise_scale},
            {"samples", a.samples_used},
            {"segments", a.segments}}},
          {"whiteness", whiteness_json(a.whiteness)},
          {"solver", solver_report_json(a.solver)},
          {"wall_time_s", a.wall_time_s}};
}

Json options_json(const IdentificationOptions& o) {
  return {{"estimator", to_string(o.estimator)},
          {"loss", to_string(o.loss)},
          {"loss_threshold", o.loss_threshold},
          {"equation_error",
           {{"filter_cutoff_hz", o.filter_cutoff_hz},
            {"min_speed_m_per_s", o.min_speed_m_per_s},
            {"use_velocity", o.use_velocity},
            {"max_iterations", o.equation_error_iterations}}},
          {"simulation_error",
           {{"segment_s", o.segment_s},
            {"continuity_weight", o.continuity_weight},
            {"substeps", o.model.substeps},
            {"max_iterations", o.simulation_error_iterations}}},
          {"confidence", o.confidence},
          {"whiteness_lags", o.whiteness_lags},
          {"threads", o.threads}};
}

/// parameter_mismatch entries, one per axis, at the lower (`upper` false) or upper end.
Json mismatch_entries(const EstimatorResult& r, bool upper) {
  Json list = Json::array();
  for (std::size_t i = 0; i < r.axes.size(); ++i) {
    const AxisIdentification& a = r.axes[i];
    Json e = {{"kind", "parameter_mismatch"}, {"axes", {static_cast<int>(i)}}};
    for (const auto& [key, index] :
         {std::pair{"mass", kMassIndex}, {"viscous", kViscousIndex}, {"coulomb", kCoulombIndex}}) {
      const ParameterEstimate& p = a.parameter(index);
      const double rel = relative(upper ? p.upper : p.lower, p.value);
      e[key] = std::isfinite(rel) ? std::max(rel, kMismatchFloor) : 0.0;
    }
    list.push_back(e);
  }
  return list;
}

Json uncertainty_json(const EstimatorResult& r, const IdentificationOptions& o, const Json& plant,
                      const Json& disturbances) {
  Json axes = Json::array();
  for (const AxisIdentification& a : r.axes) {
    Json j = {{"axis", a.axis}};
    for (const auto& [key, index] :
         {std::pair{"mass", kMassIndex}, {"viscous", kViscousIndex}, {"coulomb", kCoulombIndex}}) {
      const ParameterEstimate& p = a.parameter(index);
      j[key] = {{"relative_lower", relative(p.lower, p.value)},
                {"relative_upper", relative(p.upper, p.value)}};
    }
    const ParameterEstimate& d = a.parameter(kBiasIndex);
    j["bias_n"] = {{"lower", d.lower}, {"upper", d.upper}};
    j["covariance_available"] = a.covariance.available;
    axes.push_back(j);
  }
  const Json lower = mismatch_entries(r, false), upper = mismatch_entries(r, true);
  const auto study_plant = [&](const char* name, const Json& mismatch) {
    Json list = disturbances;
    for (const Json& m : mismatch) list.push_back(m);
    return Json{{"name", name}, {"plant", plant}, {"disturbances", list}};
  };
  Json plants = Json::array();
  plants.push_back(study_plant("identified", Json::array()));
  plants.push_back(study_plant("identified_lower", lower));
  plants.push_back(study_plant("identified_upper", upper));
  return {{"confidence", o.confidence},
          {"estimator", to_string(r.estimator)},
          {"axes", axes},
          {"parameter_mismatch", {{"lower", lower}, {"upper", upper}}},
          {"plants", plants}};
}

}  // namespace

nlohmann::ordered_json identified_plant_json(const EstimatorResult& r,
                                             const IdentificationOptions& o,
                                             const std::vector<MotionLog>& logs) {
  Json axes = Json::array();
  for (std::size_t i = 0; i < r.axes.size(); ++i) {
    const AxisIdentification& a = r.axes[i];
    Json j = {{"mass_kg", a.parameter(kMassIndex).value},
              {"viscous_n_s_per_m", a.parameter(kViscousIndex).value},
              {"coulomb_n", a.parameter(kCoulombIndex).value}};
    if (!logs.empty() && i < logs.front().axes.size() &&
        logs.front().axes[i].force_constant_n_per_a > 0.0) {
      j["force_constant_n_per_a"] = logs.front().axes[i].force_constant_n_per_a;
    }
    axes.push_back(j);
  }
  return {{"preset", "paper000"}, {"axes", axes}, {"friction", friction_json(o.model.friction)}};
}

nlohmann::ordered_json identified_disturbances_json(const EstimatorResult& r) {
  Json list = Json::array();
  for (std::size_t i = 0; i < r.axes.size(); ++i) {
    list.push_back({{"kind", "constant"},
                    {"force_n", r.axes[i].parameter(kBiasIndex).value},
                    {"axes", {static_cast<int>(i)}}});
  }
  return list;
}

nlohmann::ordered_json identification_results_json(
    const IdentificationSummary& summary, const std::vector<MotionLog>& estimation,
    const std::vector<MotionLog>& validation, const LogFormat& format,
    const IdentificationOptions& o, const nlohmann::ordered_json& context, bool accept_failed) {
  const Json ctx = with_ceres_version(context);

  Json logs = Json::array();
  for (const MotionLog& l : estimation) logs.push_back(log_json(l, "estimation"));
  for (const MotionLog& l : validation) logs.push_back(log_json(l, "validation"));

  Json model = {
      {"equation", o.model.stribeck ? "m q'' + c q' + L f(q') + S exp(-(q'/v_st)^2) f(q') + d = tau"
                                    : "m q'' + c q' + L f(q') + d = tau"},
      {"friction", friction_json(o.model.friction)},
      {"friction_velocity_scale_fixed", true},
      {"stribeck", o.model.stribeck}};
  if (o.model.stribeck) {
    model["stribeck_velocity_m_per_s"] = o.model.stribeck_velocity_m_per_s;
    model["stribeck_note"] =
        "the simulator has no Stribeck term: the plant block carries m, c and L only; stribeck_n "
        "is in the "
        "estimates";
  }

  Json estimators = Json::array();
  for (const EstimatorResult& e : summary.estimators) {
    Json axes = Json::array();
    for (const AxisIdentification& a : e.axes) axes.push_back(axis_json(a));
    estimators.push_back({{"estimator", to_string(e.estimator)},
                          {"status", fit_status(e.failed())},
                          {"wall_time_s", e.wall_time_s},
                          {"axes", axes}});
  }

  const EstimatorResult& selected = summary.result();
  std::vector<FitProblem> reasons;
  for (const AxisIdentification& a : selected.axes)
    reasons.insert(reasons.end(), a.problems.begin(), a.problems.end());
  Json doc = {{"schema_version", kIdentificationSchemaVersion},
              {"kind", "identify"},
              {"status", fit_status(summary.failed())},
              {"reasons", problems_json(reasons)},
              {"accepted_failed", summary.failed() && accept_failed},
              {"context", ctx},
              {"logs", logs},
              {"log_format", log_format_json(format, estimation)},
              {"options", options_json(o)},
              {"model", model},
              {"notes", summary.notes},
              {"selected_estimator", to_string(selected.estimator)},
              {"estimators", estimators}};
  if (!summary.failed() || accept_failed) {
    const Json plant = identified_plant_json(selected, o, estimation);
    const Json disturbances = identified_disturbances_json(selected);
    doc["plant"] = plant;
    doc["disturbances"] = disturbances;
    doc["uncertainty"] = uncertainty_json(selected, o, plant, disturbances);
  }
  return doc;
}

ValidationLog validation_log(const IdentificationSummary& summary,
                             const std::vector<MotionLog>& estimation,
                             const std::vector<MotionLog>& validation, int max_rows) {
  const EstimatorResult& selected = summary.result();
  std::vector<const MotionLog*> logs;
  for (const MotionLog& l : estimation) logs.push_back(&l);
  for (const MotionLog& l : validation) logs.push_back(&l);
  std::vector<ValidationSeries> series;
  for (const std::size_t l : validation_log_indices(estimation.size(), validation.size())) {
    ValidationSeries s{l, logs[l], {}};
    for (std::size_t i = 0; i < selected.axes.size() && i < logs[l]->axes.size(); ++i) {
      const AxisIdentification& a = selected.axes[i];
      if (l >= a.fits.size())
        throw std::logic_error("validation_log: the fits do not match the logs");
      s.channels.push_back({a.axis, &logs[l]->axes[i].position_m, &a.fits[l].simulated_position_m});
    }
    series.push_back(std::move(s));
  }
  return make_validation_log(to_string(selected.estimator), !validation.empty(), series, max_rows);
}

}  // namespace feedtune
