#include "controller/recursive_terminal_smc.h"

#include <cmath>
#include <string>
#include <utility>

namespace feedtune {

namespace {

constexpr const char* kType[] = {"so_rtsm", "artsm"};

// Table 3 of paper 000 (both axes).
constexpr double kEtaIInv[4] = {10.0, 0.01, 0.001, 0.0001};
constexpr double kEtaPInv[4] = {60.0, 0.06, 0.006, 0.0006};

}  // namespace

std::vector<GainSpec> RecursiveTerminalSmc::gain_specs(Variant variant) {
  std::vector<GainSpec> g = {
      {"lam1", 8.0e5, 1.0e2, 1.0e8, GainScale::kLog, "1/s^2", "terminal surface gain on sig(e)^g1"},
      {"lam2", 1.0e3, 1.0e0, 1.0e5, GainScale::kLog, "1/s", "terminal surface gain on sig(e')^g2"},
      {"g1", 0.9, 0.5, 0.99, GainScale::kLinear, "-", "terminal exponent g1 in (0, 1); g2 = 2 g1/(1 + g1)"},
      {"lam", 8.0e3, 1.0e1, 1.0e6, GainScale::kLog, "1/s", "recursive integral surface gain"},
      {"v1_over_v2", 99.0 / 101.0, 0.5, 0.999, GainScale::kLinear, "-", "exponent of the sigma integral (v1 < v2)"},
  };
  for (int j = 0; j < 4; ++j) {
    g.push_back({"eta_i_inv_" + std::to_string(j), kEtaIInv[j], 1.0e-9, 1.0e4, GainScale::kLog, "-",
                 "integral adaptation rate 1/etaI_" + std::to_string(j)});
  }
  for (int j = 0; j < 4; ++j) {
    g.push_back({"a_initial_" + std::to_string(j), 0.0, 0.0, 1.0e6, GainScale::kLinear, "-",
                 "initial integral adaptive gain aI_" + std::to_string(j) + "(0)"});
  }
  if (variant == Variant::kProposed) {
    // Linear scale with 0 included: zero proportional gains give the SO-RTSM law exactly.
    for (int j = 0; j < 4; ++j) {
      g.push_back({"eta_p_inv_" + std::to_string(j), kEtaPInv[j], 0.0, 100.0 * kEtaPInv[j],
                   GainScale::kLinear, "-", "proportional terminal adaptation 1/etaP_" + std::to_string(j)});
    }
    g.push_back({"beta", 99.0 / 101.0, 0.1, 1.0, GainScale::kLinear, "-", "exponent of |s| in the proportional gains"});
  }
  return g;
}

RecursiveTerminalSmc::RecursiveTerminalSmc(Variant variant, GainVector gains, FeedDrive nominal,
                                           double sample_time)
    : Controller(kType[static_cast<int>(variant)], std::move(gains), std::move(nominal), sample_time),
      variant_(variant) {
  const GainVector& g = this->gains();
  lam1_ = g["lam1"];
  lam2_ = g["lam2"];
  g1_ = g["g1"];
  g2_ = 2.0 * g1_ / (1.0 + g1_);
  lam_ = g["lam"];
  v_ratio_ = g["v1_over_v2"];
  beta_ = variant == Variant::kProposed ? g["beta"] : 1.0;
  for (int j = 0; j < 4; ++j) {
    const std::string n = std::to_string(j);
    eta_i_inv_[j] = g["eta_i_inv_" + n];
    a_initial_[j] = g["a_initial_" + n];
    eta_p_inv_[j] = variant == Variant::kProposed ? g["eta_p_inv_" + n] : 0.0;
  }
}

std::vector<std::string> RecursiveTerminalSmc::state_names() const {
  return {"sigma_integral", "switching_force", "a_integral_0", "a_integral_1", "a_integral_2", "a_integral_3"};
}

std::vector<std::string> RecursiveTerminalSmc::signal_names() const {
  return {"s", "sigma", "switching_force", "a_0", "a_1", "a_2", "a_3"};
}

double RecursiveTerminalSmc::sliding_sigma(const AxisReference& r, const AxisMeasurement& y) const {
  const double e = r.position - y.position;
  const double de = r.velocity - y.velocity;
  const double dde = r.acceleration - y.acceleration;
  return dde + lam2_ * signed_power(de, g2_) + lam1_ * signed_power(e, g1_);
}

void RecursiveTerminalSmc::initialize(ControllerState& state, const ControllerInput& in) const {
  for (int i = 0; i < state.axes; ++i) {
    double* x = state.axis_states(i);
    const auto a = static_cast<std::size_t>(i);
    x[kSigmaIntegral] = -sliding_sigma(in.reference[a], in.measurement[a]) / lam_;
    x[kSwitchingForce] = 0.0;
    for (int j = 0; j < 4; ++j) x[kIntegralGain0 + j] = a_initial_[j];
  }
}

void RecursiveTerminalSmc::compute(ControllerState& state, const ControllerInput& in,
                                   std::span<double> force) const {
  const double ts = sample_time();
  for (std::size_t a = 0; a < force.size(); ++a) {
    const int axis = static_cast<int>(a);
    const AxisReference& r = in.reference[a];
    const AxisMeasurement& y = in.measurement[a];
    const AxisParameters& p = nominal().axes[a];
    double* x = state.axis_states(axis);

    const double e = r.position - y.position;
    const double de = r.velocity - y.velocity;
    const double dde = r.acceleration - y.acceleration;
    const double surface_terms = lam2_ * signed_power(de, g2_) + lam1_ * signed_power(e, g1_);
    const double sigma = dde + surface_terms;
    const double s = sigma + lam_ * x[kSigmaIntegral];
    const double abs_s = std::abs(s);
    // The baseline has no proportional gains: skip their power (a per-controller constant,
    // not a data-dependent branch).
    const double abs_s_beta = variant_ == Variant::kProposed ? std::pow(abs_s, beta_) : 0.0;

    // |q^(j)| for j = 0..3 with |q^(0)| := 1.
    const double magnitude[4] = {1.0, std::abs(y.position), std::abs(y.velocity), std::abs(y.acceleration)};
    double gain_sum = 0.0;  // sum_j a_j |q^(j)|
    double* sig = state.axis_signals(axis);
    for (int j = 0; j < 4; ++j) {
      const double a_j = x[kIntegralGain0 + j] + eta_p_inv_[j] * magnitude[j] * abs_s_beta;
      sig[kSignalGain0 + j] = a_j;
      gain_sum += a_j * magnitude[j];
    }

    force[a] = p.mass * (r.acceleration + surface_terms + lam_ * x[kSigmaIntegral]) +
               friction_force(p, nominal().friction, y.velocity) + x[kSwitchingForce];
    sig[kSignalS] = s;
    sig[kSignalSigma] = sigma;
    sig[kSignalSwitchingForce] = x[kSwitchingForce];

    // Integrator steps, each skipped while it would wind further into a saturated actuator.
    const AxisActuatorFeedback& act = in.actuator[a];
    const double clipped_side = sign(act.commanded - act.applied);
    const double saturated = act.saturated() ? 1.0 : 0.0;
    const double sigma_rate = signed_power(sigma, v_ratio_);
    const double switching_rate = p.mass * gain_sum * sign(s);
    const double keep_sigma = 1.0 - saturated * (sign(sigma_rate) == clipped_side ? 1.0 : 0.0);
    const double keep_switching = 1.0 - saturated * (sign(switching_rate) == clipped_side ? 1.0 : 0.0);
    x[kSigmaIntegral] += keep_sigma * ts * sigma_rate;
    x[kSwitchingForce] += keep_switching * ts * switching_rate;
    for (int j = 0; j < 4; ++j) {
      x[kIntegralGain0 + j] += (1.0 - saturated) * ts * eta_i_inv_[j] * magnitude[j] * abs_s;
    }
  }
}

}  // namespace feedtune
