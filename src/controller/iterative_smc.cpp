#include "controller/iterative_smc.h"

#include <algorithm>
#include <cmath>

namespace feedtune {

namespace {
const char* type_name(IterativeSmc::Variant v) {
  switch (v) {
    case IterativeSmc::Variant::kGlobalIterative: return "gismc";
    case IterativeSmc::Variant::kModifiedAdaptive: return "modified_adaptive_smc";
    case IterativeSmc::Variant::kTraditional: return "smc_learning";
  }
  return "unknown";
}
}  // namespace

std::vector<GainSpec> IterativeSmc::gain_specs(Variant variant) {
  std::vector<GainSpec> g = {
      {"lambda", 6.0, 0.1, 1.0e4, GainScale::kLog, "1/s", "sliding surface s = lambda e + e'"},
      {"a", 10.0, 0.01, 1.0e4, GainScale::kLog, "1/(unit/s)",
       "slope of the sigmoid sigm_a(s) = tanh(a s / 2)"},
      {"gamma_initial", 1.0, 0.0, 10.0, GainScale::kLinear, "command",
       "Gamma(0), the fixed gain of C3"},
      {"length_unit", 1.0, 1.0, 1.0e6, GainScale::kLog, "1/m",
       "s is formed in this unit: 1 = m, 1e3 = mm"},
  };
  if (variant != Variant::kTraditional) {
    g.push_back({"gamma_bar", 1000.0, 0.0, 1.0e7, GainScale::kLinear, "command/unit",
                 "adaptation rate Gamma' = Gamma_bar |s|"});
  }
  if (variant == Variant::kModifiedAdaptive) {
    g.push_back({"epsilon", 0.01, 0.0, 1.0e3, GainScale::kLinear, "unit/s",
                 "band inside which Gamma falls"});
  }
  return g;
}

IterativeSmc::IterativeSmc(Variant variant, GainVector gains, FeedDrive nominal,
                           double sample_time)
    : Controller(type_name(variant), std::move(gains), std::move(nominal), sample_time),
      variant_(variant),
      lambda_(this->gains()["lambda"]),
      a_(this->gains()["a"]),
      gamma_initial_(this->gains()["gamma_initial"]),
      unit_(this->gains()["length_unit"]),
      gamma_bar_(variant == Variant::kTraditional ? 0.0 : this->gains()["gamma_bar"]),
      epsilon_(variant == Variant::kModifiedAdaptive ? this->gains()["epsilon"] : 0.0) {}

void IterativeSmc::initialize(ControllerState& state, const ControllerInput&) const {
  for (int c = 0; c < state.axes; ++c) state.axis_states(c)[0] = gamma_initial_;
}

void IterativeSmc::compute(ControllerState& state, const ControllerInput& in,
                           std::span<double> force) const {
  const double ts = sample_time();
  for (int c = 0; c < state.axes; ++c) {
    const auto i = static_cast<std::size_t>(c);
    double& gamma = state.axis_states(c)[0];
    const double e = in.measurement[i].position - in.reference[i].position;
    const double de = in.measurement[i].velocity - in.reference[i].velocity;
    const double s = unit_ * (lambda_ * e + de);
    const double ku = nominal().motors[i].force_constant;
    const double u = -gamma * std::tanh(0.5 * a_ * s);
    force[i] = ku * u;
    double* signals = state.axis_signals(c);
    signals[0] = s;
    signals[1] = gamma;
    // Adaptation, frozen while the command exceeds the limit (anti-windup); Gamma >= 0.
    if (std::abs(force[i]) <= in.force_limit_n) {
      const double rate = variant_ == Variant::kModifiedAdaptive
                              ? gamma_bar_ * std::abs(s) * (std::abs(s) > epsilon_ ? 1.0 : -1.0)
                              : gamma_bar_ * std::abs(s);
      gamma = std::max(0.0, gamma + ts * rate);
    }
  }
}

}  // namespace feedtune
