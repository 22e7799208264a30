#include "controller/recursive_terminal_smc.h"

#include "core/lanes.h"
#include "plant/friction_lanes.h"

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
  const auto law = [&](std::size_t l) -> const RecursiveTerminalSmc& {
    return static_cast<const RecursiveTerminalSmc&>(*lane(l).controller);
  };
  const auto gains = [&](auto member) {
    return Lanes::gather([&](std::size_t l) { return law(l).*member; });
  };
  const Lanes lam1 = gains(&RecursiveTerminalSmc::lam1_), lam2 = gains(&RecursiveTerminalSmc::lam2_),
              g1 = gains(&RecursiveTerminalSmc::g1_), g2 = gains(&RecursiveTerminalSmc::g2_),
              lam = gains(&RecursiveTerminalSmc::lam_), v_ratio = gains(&RecursiveTerminalSmc::v_ratio_),
              beta = gains(&RecursiveTerminalSmc::beta_);
  // The baseline has no proportional gains: its lanes skip their power.
  const Lanes proposed = Lanes::gather(
      [&](std::size_t l) { return law(l).variant_ == Variant::kProposed ? 1.0 : 0.0; });
  bool any_proposed = false;
  for (std::size_t l = 0; l < runs; ++l) any_proposed = any_proposed || law(l).variant_ == Variant::kProposed;
  std::array<Lanes, 4> eta_i_inv, eta_p_inv;
  for (std::size_t j = 0; j < 4; ++j) {
    eta_i_inv[j] = Lanes::gather([&](std::size_t l) { return law(l).eta_i_inv_[j]; });
    eta_p_inv[j] = Lanes::gather([&](std::size_t l) { return law(l).eta_p_inv_[j]; });
  }
  const double ts = sample_time();
  const Lanes zero(0.0), one(1.0);
  const std::size_t channels = lanes.front().input->reference.size();
  for (std::size_t a = 0; a < channels; ++a) {
    const int axis = static_cast<int>(a);
    const auto input = [&](auto field) {
      return Lanes::gather([&](std::size_t l) { return field(*lane(l).input); });
    };
    const Lanes rp = input([&](const ControllerInput& in) { return in.reference[a].position; });
    const Lanes rv = input([&](const ControllerInput& in) { return in.reference[a].velocity; });
    const Lanes ra = input([&](const ControllerInput& in) { return in.reference[a].acceleration; });
    const Lanes yp = input([&](const ControllerInput& in) { return in.measurement[a].position; });
    const Lanes yv = input([&](const ControllerInput& in) { return in.measurement[a].velocity; });
    const Lanes ya = input([&](const ControllerInput& in) { return in.measurement[a].acceleration; });
    const Lanes commanded = input([&](const ControllerInput& in) { return in.actuator[a].commanded; });
    const Lanes applied = input([&](const ControllerInput& in) { return in.actuator[a].applied; });
    const auto state = [&](int k) {
      return Lanes::gather([&](std::size_t l) { return lane(l).state->axis_states(axis)[k]; });
    };
    const Lanes sigma_integral = state(kSigmaIntegral), switching_force = state(kSwitchingForce);
    std::array<Lanes, 4> integral_gain;
    for (int j = 0; j < 4; ++j) integral_gain[static_cast<std::size_t>(j)] = state(kIntegralGain0 + j);
    const Lanes mass = Lanes::gather([&](std::size_t l) { return law(l).nominal().axes[a].mass; });
    const FrictionLanes friction = FrictionLanes::gather(
        [&](std::size_t l) -> const AxisParameters& { return law(l).nominal().axes[a]; },
        [&](std::size_t l) -> const FrictionModel& { return law(l).nominal().friction; });

    const Lanes e = rp - yp;
    const Lanes de = rv - yv;
    const Lanes dde = ra - ya;
    const Lanes surface_terms = lam2 * signed_power(de, g2) + lam1 * signed_power(e, g1);
    const Lanes sigma = dde + surface_terms;
    const Lanes s = sigma + lam * sigma_integral;
    const Lanes abs_s = abs(s);
    const Lanes abs_s_beta = any_proposed ? select_where(proposed, pow(abs_s, beta), zero) : zero;

    // |q^(j)| for j = 0..3 with |q^(0)| := 1.
    const std::array<Lanes, 4> magnitude = {one, abs(yp), abs(yv), abs(ya)};
    Lanes gain_sum = zero;  // sum_j a_j |q^(j)|
    std::array<Lanes, 4> adaptive_gain;
    for (std::size_t j = 0; j < 4; ++j) {
      adaptive_gain[j] = integral_gain[j] + eta_p_inv[j] * magnitude[j] * abs_s_beta;
      gain_sum = gain_sum + adaptive_gain[j] * magnitude[j];
    }
    const Lanes command = mass * (ra + surface_terms + lam * sigma_integral) +
                          friction.force(yv) + switching_force;

    // Integrator steps, each skipped while it would wind further into a saturated actuator.
    const Lanes clipped_side = sign(commanded - applied);
    const Lanes saturated = one - equal_as_one(commanded, applied);
    const Lanes sigma_rate = signed_power(sigma, v_ratio);
    const Lanes switching_rate = mass * gain_sum * sign(s);
    const Lanes keep_sigma = one - saturated * equal_as_one(sign(sigma_rate), clipped_side);
    const Lanes keep_switching = one - saturated * equal_as_one(sign(switching_rate), clipped_side);
    const Lanes next_sigma_integral = sigma_integral + keep_sigma * ts * sigma_rate;
    const Lanes next_switching_force = switching_force + keep_switching * ts * switching_rate;
    std::array<std::array<double, kMaxLanes>, 4> next_gain, gain_signal;
    for (std::size_t j = 0; j < 4; ++j) {
      next_gain[j] = (integral_gain[j] + (one - saturated) * ts * eta_i_inv[j] * magnitude[j] * abs_s).values();
      gain_signal[j] = adaptive_gain[j].values();
    }

    const auto force = command.values(), s_value = s.values(), sigma_value = sigma.values(),
               switching_value = switching_force.values(),
               sigma_integral_value = next_sigma_integral.values(),
               switching_force_value = next_switching_force.values();
    for (std::size_t l = 0; l < runs; ++l) {
      ControllerState& st = *lanes[l].state;
      lanes[l].force[a] = force[l];
      double* sig = st.axis_signals(axis);
      sig[kSignalS] = s_value[l];
      sig[kSignalSigma] = sigma_value[l];
      sig[kSignalSwitchingForce] = switching_value[l];
      double* x = st.axis_states(axis);
      x[kSigmaIntegral] = sigma_integral_value[l];
      x[kSwitchingForce] = switching_force_value[l];
      for (std::size_t j = 0; j < 4; ++j) {
        sig[kSignalGain0 + static_cast<int>(j)] = gain_signal[j][l];
        x[kIntegralGain0 + static_cast<int>(j)] = next_gain[j][l];
      }
    }
  }
}

}  // namespace feedtune
