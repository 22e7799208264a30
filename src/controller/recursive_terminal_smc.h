#pragma once
// Paper 000's controllers: the SO-RTSM baseline (Deng et al. 2020) and the proposed adaptive
// recursive terminal sliding mode controller (Nyobuya 2025), read as in results/paper000_reproduction.md (its equations and typos, below).

#include "controller/controller.h"

namespace feedtune {

/// Adaptive recursive terminal sliding mode control, per axis (e = q_ref - q):
///
///     sigma   = e'' + lam2 sig(e')^g2 + lam1 sig(e)^g1,        g2 = 2 g1 / (1 + g1)
///     sigmaI' = sig(sigma)^(v1/v2),                            sigmaI(0) = -sigma(0) / lam
///     s       = sigma + lam sigmaI                             (so s(0) = 0: no reaching phase)
///     tau     = m0 (q_ref'' + lam2 sig(e')^g2 + lam1 sig(e)^g1 + lam sigmaI) + c0 q' + L0 f(q')
///               + tau_sw
///     tau_sw' = m0 (a0 + a1 |q| + a2 |q'| + a3 |q''|) sgn(s),  tau_sw(0) = 0
///     a_j     = aI_j + aP_j,   aI_j' = etaI_inv_j |q^(j)| |s|,   aI_j(0) = a_initial_j
///     aP_j    = etaP_inv_j |q^(j)| |s|^beta   (proposed only; algebraic)      |q^(0)| := 1
///
/// Typos resolved as in the notes: the last term of sigma is sig(e)^g1 (the paper prints
/// sig(e')^g1 in eqs. (8), (14)); tau_eq uses the nominal c0, L0 (eq. (17) prints the true
/// ones); v1 < v2. q, q', q'' are the measured signals (q'' true or estimated, by sensor).
/// On the nominal plant m0 s = d - tau_sw, with d the disturbance force of the plant
/// m q'' + c q' + L f(q') + d = tau (the notes' rho is -d).
///
/// Discretisation (sample k, period Ts): sigma_k, s_k and tau_k are evaluated from the
/// measurements at t_k with the integrator values at t_k; then every integrator takes one
/// forward-Euler step with the rates at t_k: sigmaI += Ts sig(sigma_k)^(v1/v2),
/// tau_sw += Ts m0 (sum a_j |q^(j)|) sgn(s_k), aI_j += Ts etaI_inv_j |q^(j)| |s_k|.
/// At k = 0, sigmaI is set to -sigma_0 / lam before use, so s_0 = 0.
///
/// Anti-windup (conditional integration): while the previous command was clipped by the
/// actuator, an integrator step that would push the command further into the limit is
/// skipped: tau_sw when sgn(s) matches the clipped side, sigmaI when sgn(sigma) does, and the
/// adaptive gains aI_j (which only grow) whenever the actuator is saturated.
///
/// The per-sample maths is branch-free (copysign, abs, pow) so that a lockstep batch mode
/// can vectorise it.
class RecursiveTerminalSmc final : public Controller {
 public:
  enum class Variant { kSoRtsm, kProposed };

  RecursiveTerminalSmc(Variant variant, GainVector gains, FeedDrive nominal, double sample_time);
  /// Gains: lam1 [1/s^2 m^(1-g1)], lam2, g1, lam [1/s], v1_over_v2, eta_i_inv_0..3,
  /// a_initial_0..3, and for the proposed variant eta_p_inv_0..3 and beta.
  static std::vector<GainSpec> gain_specs(Variant variant);

  Variant variant() const { return variant_; }
  std::vector<std::string> state_names() const override;
  std::vector<std::string> signal_names() const override;
  bool reads_acceleration() const override { return true; }  // sigma uses e
  void initialize(ControllerState& state, const ControllerInput& input) const override;
  void compute(ControllerState& state, const ControllerInput& input,
               std::span<double> force) const override;

  // State layout per axis.
  static constexpr int kSigmaIntegral = 0;
  static constexpr int kSwitchingForce = 1;
  static constexpr int kIntegralGain0 = 2;  // aI_0 .. aI_3 at 2..5
  // Signal layout per axis.
  static constexpr int kSignalS = 0;
  static constexpr int kSignalSigma = 1;
  static constexpr int kSignalSwitchingForce = 2;
  static constexpr int kSignalGain0 = 3;  // a_0 .. a_3 (integral + proportional) at 3..6

 private:
  double sliding_sigma(const AxisReference& r, const AxisMeasurement& y) const;

  Variant variant_;
  double lam1_, lam2_, g1_, g2_, lam_, v_ratio_, beta_;
  double eta_i_inv_[4], eta_p_inv_[4], a_initial_[4];
};

}  // namespace feedtune
