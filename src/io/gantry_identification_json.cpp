#include "io/gantry_identification_json.h"

#include "io/gantry_json.h"
#include "io/identification_report_json.h"
#include "io/results_json.h"

#include <stdexcept>

namespace feedtune {

namespace {

using Json = nlohmann::ordered_json;

constexpr double kUm = 1e6;

Json fit_json(const GantryLogFit& f) {
  static const char* signals[4] = {"x1", "x2", "y", "twist"};
  Json j = {{"file", f.file}, {"held_out", f.held_out}, {"samples", f.samples}};
  for (std::size_t c = 0; c < 4; ++c) {
    j[signals[c]] = {{"fit_percent", f.fit_percent[c]}, {"rms_error_um", f.rms_error_m[c] * kUm}};
  }
  return j;
}

Json estimator_json(const GantryEstimatorResult& e, bool accept_failed) {
  Json parameters = Json::object(), names = Json::array();
  for (const ParameterEstimate& p : e.parameters) {
    parameters[p.name] = parameter_estimate_json(p, true);
    names.push_back(p.name);
  }
  const CovarianceReport& c = e.covariance;
  const Json covariance = covariance_report_json(
      c, "batch-means sandwich on (J'J)^-1 of the normal matrix with the segment states");
  Json fits = Json::array();
  for (const GantryLogFit& f : e.fits) fits.push_back(fit_json(f));
  Json residual = {
      {"unit", e.residual_unit}, {"samples", e.samples_used}, {"segments", e.segments}};
  Json white = Json::object();
  for (std::size_t i = 0; i < 3; ++i) {
    residual[kGantryCarriages[i]] = {{"rms", e.residual_rms[i]}, {"noise_scale", e.noise_scale[i]}};
    white[kGantryCarriages[i]] = whiteness_json(e.whiteness[i]);
  }
  Json j = {{"estimator", to_string(e.estimator)},
            {"status", fit_status(e.failed())},
            {"reasons", problems_json(e.problems)},
            {"wall_time_s", e.wall_time_s},
            {"parameters", parameters},
            {"correlation", {{"parameters", names}, {"matrix", c.correlation}}},
            {"covariance", covariance},
            {"fit", fits},
            {"residual", residual},
            {"whiteness", white},
            {"solver", solver_report_json(e.solver)}};
  if (!e.failed() || accept_failed) j["gantry"] = gantry_parameters_json(e.plant);
  return j;
}

}  // namespace

nlohmann::ordered_json gantry_identification_results_json(
    const GantryIdentificationSummary& summary, const std::vector<MotionLog>& estimation,
    const std::vector<MotionLog>& validation, const LogFormat& format,
    const GantryIdentificationOptions& o, const nlohmann::ordered_json& context,
    bool accept_failed) {
  const Json ctx = with_ceres_version(context);
  Json logs = Json::array();
  for (const MotionLog& l : estimation) logs.push_back(log_json(l, "estimation"));
  for (const MotionLog& l : validation) logs.push_back(log_json(l, "validation"));
  Json identified = Json::array();
  for (int i = 0; i < o.parameter_count(); ++i) identified.push_back(gantry_parameter_name(i));
  const Json model = {{"equation",
                       "M(q) q'' + c(q, q') + D q' + K q + J^T f_c(x') = J^T F, q = [X, Theta, Y], "
                       "x = [x1, x2, y]"},
                      {"identified", identified},
                      {"masses", o.estimate_masses ? "estimated" : "known"},
                      {"flexure_note",
                       "only k_tau1 + k_tau2 and mu_tau1 + mu_tau2 are identifiable; the gantry "
                       "block carries sum / 2 each"},
                      {"friction_velocity_scale_m_per_s", o.known.friction_velocity_scale},
                      {"friction_velocity_scale_fixed", true},
                      {"known", gantry_parameters_json(o.known)}};
  const Json options = {{"estimator", to_string(o.estimator)},
                        {"estimate_masses", o.estimate_masses},
                        {"substeps", o.substeps},
                        {"loss", to_string(o.loss)},
                        {"loss_threshold", o.loss_threshold},
                        {"equation_error",
                         {{"filter_cutoff_hz", o.filter_cutoff_hz},
                          {"min_speed_m_per_s", o.min_speed_m_per_s},
                          {"max_iterations", o.equation_error_iterations}}},
                        {"simulation_error",
                         {{"segment_s", o.segment_s},
                          {"continuity_weight", o.continuity_weight},
                          {"max_iterations", o.simulation_error_iterations}}},
                        {"confidence", o.confidence},
                        {"whiteness_lags", o.whiteness_lags},
                        {"threads", o.threads}};
  Json estimators = Json::array();
  for (const GantryEstimatorResult& e : summary.estimators)
    estimators.push_back(estimator_json(e, accept_failed));
  const GantryEstimatorResult& selected = summary.result();
  Json doc = {{"schema_version", kIdentificationSchemaVersion},
              {"kind", "identify_gantry"},
              {"status", fit_status(summary.failed())},
              {"reasons", problems_json(selected.problems)},
              {"accepted_failed", summary.failed() && accept_failed},
              {"context", ctx},
              {"logs", logs},
              {"log_format", log_format_json(format, estimation)},
              {"options", options},
              {"model", model},
              {"notes", summary.notes},
              {"selected_estimator", to_string(selected.estimator)},
              {"estimators", estimators}};
  if (!summary.failed() || accept_failed) doc["gantry"] = gantry_parameters_json(selected.plant);
  return doc;
}

ValidationLog gantry_validation_log(const GantryIdentificationSummary& summary,
                                    const std::vector<MotionLog>& estimation,
                                    const std::vector<MotionLog>& validation, int max_rows) {
  const GantryEstimatorResult& selected = summary.result();
  std::vector<const MotionLog*> logs;
  for (const MotionLog& l : estimation) logs.push_back(&l);
  for (const MotionLog& l : validation) logs.push_back(&l);
  if (selected.fits.size() != logs.size())
    throw std::logic_error("gantry_validation_log: the fits do not match the logs");
  std::vector<ValidationSeries> series;
  for (const std::size_t l : validation_log_indices(estimation.size(), validation.size())) {
    ValidationSeries s{l, logs[l], {}};
    for (std::size_t c = 0; c < 3; ++c) {
      s.channels.push_back({kGantryCarriages[c], &logs[l]->axes[c].position_m,
                            &selected.fits[l].simulated_position_m[c]});
    }
    series.push_back(std::move(s));
  }
  return make_validation_log(to_string(selected.estimator), !validation.empty(), series, max_rows);
}

}  // namespace feedtune
