#include "io/identification_report_json.h"

namespace feedtune {

nlohmann::ordered_json solver_report_json(const SolverReport& s) {
  return {{"brief_report", s.brief_report},
          {"termination", s.termination},
          {"message", s.message},
          {"converged", s.converged},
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
  nlohmann::ordered_json j = {{"available", c.available},
                              {"method", method},
                              {"block_length_samples", c.block_length},
                              {"blocks", c.blocks},
                              {"correlation_length_samples", c.correlation_length},
                              {"t_quantile", c.quantile}};
  if (!c.message.empty()) j["message"] = c.message;
  return j;
}

}  // namespace feedtune
