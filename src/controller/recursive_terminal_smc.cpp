#include "controller/recursive_terminal_smc.h"

#include <array>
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
  const ControllerLane lane{this, &state, &in, force.data()};
  compute_lanes(std::span<const ControllerLane>(&lane, 1));
}

void RecursiveTerminalSmc::compute_lanes(std::span<const ControllerLane> lanes) const {
  // Idle lanes (fewer runs than kMaxLanes) repeat lane 0; their results are not stored.
  const std::size_t runs = lanes.size();
  const auto lane = [&](std::size_t l) -> const ControllerLane& { return lanes[l < runs ? l : 0]; };
  RtsmLanes k;
  for (std::size_t l = 0; l < kMaxLanes; ++l) {
    const auto& law = static_cast<const RecursiveTerminalSmc&>(*lane(l).controller);
    k.lam1[l] = law.lam1_;
    k.lam2[l] = law.lam2_;
    k.g1[l] = law.g1_;
    k.g2[l] = law.g2_;
    k.lam[l] = law.lam_;
    k.v_ratio[l] = law.v_ratio_;
    k.beta[l] = law.beta_;
    const bool proposed = law.variant_ == Variant::kProposed;
    k.proposed[l] = proposed ? 1.0 : 0.0;
    k.any_proposed = k.any_proposed || proposed;
    for (std::size_t j = 0; j < 4; ++j) {
      k.eta_i_inv[j][l] = law.eta_i_inv_[j];
      k.eta_p_inv[j][l] = law.eta_p_inv_[j];
    }
  }
  for (std::size_t a = 0; a < lanes.front().input->reference.size(); ++a) {
    const int axis = static_cast<int>(a);
    for (std::size_t l = 0; l < kMaxLanes; ++l) {
      const double* x = lane(l).state->axis_states(axis);
      k.sigma_integral[l] = x[kSigmaIntegral];
      k.switching_force[l] = x[kSwitchingForce];
      for (std::size_t j = 0; j < 4; ++j) k.integral_gain[j][l] = x[kIntegralGain0 + static_cast<int>(j)];
    }
    rtsm_law(runs, channel_lanes(lanes, a), k, sample_time());
    for (std::size_t l = 0; l < runs; ++l) {
      ControllerState& st = *lanes[l].state;
      lanes[l].force[a] = k.force[l];
      double* sig = st.axis_signals(axis);
      sig[kSignalS] = k.s[l];
      sig[kSignalSigma] = k.sigma[l];
      sig[kSignalSwitchingForce] = k.switching_signal[l];
      double* x = st.axis_states(axis);
      x[kSigmaIntegral] = k.sigma_integral[l];
      x[kSwitchingForce] = k.switching_force[l];
      for (std::size_t j = 0; j < 4; ++j) {
        sig[kSignalGain0 + static_cast<int>(j)] = k.adaptive_gain[j][l];
        x[kIntegralGain0 + static_cast<int>(j)] = k.integral_gain[j][l];
      }
    }
  }
}

}  // namespace feedtune
