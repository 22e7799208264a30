#pragma once
// System identification of paper 001's flexure-linked gantry from its logs (README, "System
// identification", "Gantry"), the same way identify.h identifies the feed drive.
//
// Model: the simulator's plant (plant/gantry_dynamics.h), q = [X, Theta, Y],
//
//     M(q) q'' + c(q, q') + D q' + K q + J^T f_c(x') = J^T F,   x = [x1, x2, y] carriages,
//
// with the carriage viscous frictions mu_k1, mu_k2, mu_ky, the Coulomb frictions L1, L2, Ly
// (L tanh(x' / v_s), v_s fixed, not fitted), the flexure stiffness and damping, and the masses
// m1, m2, m_ca, m_e either known (the default: given with the geometry) or estimated. Only the
// sums k_tau1 + k_tau2 and mu_tau1 + mu_tau2 enter the dynamics (K = diag(0, k_tau1 + k_tau2, 0),
// and the flexure damping likewise), so the sums are fitted; a plant block carries each half as
// sum / 2. Every parameter is positive: Ceres fits phi with theta = scale exp(phi).
//
// Data: per log the encoder readings of the three carriages and the motor forces F1, F2, Fy
// (the CSV of `feedtune trials --log`, log-every 1: the force of row k is held over
// [t_k, t_k+1)).
//
// (a) Equation error (always; the starting point). Carriage positions and forces pass the same
//     zero-phase low-pass (identification/statistics.h); q = gantry_coordinates(x) of the
//     filtered positions; q', q'' are central differences; the force of sample k is
//     (F_{k-1} + F_k) / 2. The residual is the motor force error F - gantry_motor_forces(q, q',
//     q'') per carriage, divided by that carriage's robust noise scale. Friction acts on each
//     carriage alone, so each carriage's residual leaves out the samples within two filter
//     periods of its own slow stretches (|x_c'| < min speed) and of the log's ends. Linear in
//     the parameters: a weighted closed-form least squares starts Ceres.
// (b) Simulation error by multiple shooting (default). Each log is cut into segments; each
//     segment's initial state (q, q') is a parameter; the model is integrated over the segment
//     with the recorded forces held, by gantry_rk4_step (the trials' integrator, `substeps`
//     steps per sample) with autodiff (ceres::Jet) through the templated plant; residuals are
//     measured minus simulated carriage positions, plus weighted continuity defects between
//     consecutive segments. Started from (a).
//
// Uncertainty, as for the feed drive: a batch-means sandwich built on C = (J'J)^-1 (here from
// the assembled sparse normal matrix, with the segment states) and each residual's influence
// C J_k' r_k, summed over blocks of samples longer than the residuals' correlation length;
// Student-t intervals with (blocks - 1) degrees of freedom on log theta. A problem whose normal
// matrix is singular (a parameter the logs do not excite at all) reports no covariance, with the
// reason. A weakly excited parameter gets a wide interval (reported, not hidden).
//
// Fit: the identified model run free over each whole log from a fitted initial state with the
// recorded forces, NRMSE fit (statistics.h) of x1, x2, y and of the twist x1 - x2, which is what
// the flexure shows in.

#include "identification/identify.h"
#include "identification/motion_log.h"
#include "identification/statistics.h"
#include "plant/gantry_dynamics.h"

#include <array>
#include <string>
#include <vector>

namespace feedtune {

/// Index of each identified gantry parameter in the parameter array.
enum GantryParameterIndex : int {
  kGantryViscous1 = 0,
  kGantryViscous2 = 1,
  kGantryViscousY = 2,
  kGantryCoulomb1 = 3,
  kGantryCoulomb2 = 4,
  kGantryCoulombY = 5,
  kGantryFlexureStiffness = 6,  ///< k_tau1 + k_tau2
  kGantryFlexureDamping = 7,    ///< mu_tau1 + mu_tau2
  kGantryMass1 = 8,
  kGantryMass2 = 9,
  kGantryMassCrossArm = 10,
  kGantryMassEndEffector = 11
};
inline constexpr int kGantryFrictionParameters = 8;  ///< with the masses known
inline constexpr int kGantryMaxParameters = 12;      ///< with the masses estimated

/// "mu_k1_n_s_per_m", ..., "k_tau_sum_n_m_per_rad", "mu_tau_sum_n_m_s_per_rad", "m1_kg", ...
std::string gantry_parameter_name(int index);
std::string gantry_parameter_unit(int index);

/// The parameter array of a plant (flexure sums), in GantryParameterIndex order.
std::array<double, kGantryMaxParameters> gantry_parameter_vector(const GantryParameters& plant);

/// `known` with the first `count` parameters of theta in (each flexure half = sum / 2).
template <typename T>
GantryParametersT<T> gantry_parameters_with(const GantryParameters& known, const T* theta,
                                            int count) {
  GantryParametersT<T> p;
  p.m1 = T(known.m1);
  p.m2 = T(known.m2);
  p.m_ca = T(known.m_ca);
  p.m_e = T(known.m_e);
  p.l_ca = T(known.l_ca);
  p.w_ca = T(known.w_ca);
  p.l_e = T(known.l_e);
  p.friction_velocity_scale = known.friction_velocity_scale;
  p.mu_k1 = theta[kGantryViscous1];
  p.mu_k2 = theta[kGantryViscous2];
  p.mu_ky = theta[kGantryViscousY];
  p.coulomb1 = theta[kGantryCoulomb1];
  p.coulomb2 = theta[kGantryCoulomb2];
  p.coulomb_y = theta[kGantryCoulombY];
  p.k_tau1 = p.k_tau2 = theta[kGantryFlexureStiffness] * 0.5;
  p.mu_tau1 = p.mu_tau2 = theta[kGantryFlexureDamping] * 0.5;
  if (count > kGantryMass1) {
    p.m1 = theta[kGantryMass1];
    p.m2 = theta[kGantryMass2];
    p.m_ca = theta[kGantryMassCrossArm];
    p.m_e = theta[kGantryMassEndEffector];
  }
  return p;
}

struct GantryIdentificationOptions : EstimationOptions {
  /// Geometry, v_s, and the masses (held unless estimate_masses); its friction and flexure
  /// values are not used (the equation error's least squares starts the fit).
  GantryParameters known;
  bool estimate_masses = false;
  int substeps = 2;  ///< RK4 steps per sample (the trials' default)
  int parameter_count() const {
    return estimate_masses ? kGantryMaxParameters : kGantryFrictionParameters;
  }
};

/// Empty when the options are usable, else the first problem.
std::string validate(const GantryIdentificationOptions& options);

/// The three carriage channels, and the twist x1 - x2 of the fits.
inline constexpr const char* kGantryCarriages[3] = {"x1", "x2", "y"};

/// Fit of the free-running model on one log, per carriage x1, x2, y and the twist x1 - x2.
struct GantryLogFit {
  std::string file;
  bool held_out = false;
  int samples = 0;
  std::array<double, 4> fit_percent{};  ///< NaN when the simulation did not stay finite
  std::array<double, 4> rms_error_m{};
  /// The free run's carriage positions x1, x2, y at every sample [m] (what the fit scores).
  std::array<std::vector<double>, 3> simulated_position_m;
};

struct GantryEstimatorResult {
  Estimator estimator = Estimator::kEquationError;
  std::vector<ParameterEstimate> parameters;  ///< in GantryParameterIndex order
  CovarianceReport covariance;
  SolverReport solver;
  std::array<WhitenessTest, 3> whiteness;  ///< per carriage residual
  std::array<double, 3> residual_rms{};    ///< per carriage, raw, in residual_unit
  std::array<double, 3> noise_scale{};     ///< robust scale each carriage's residual was divided by
  std::string residual_unit;               ///< "N" (equation error) or "m" (simulation error)
  int samples_used = 0;                    ///< residual entries (carriage x sample) fitted
  int segments = 0;                        ///< multiple-shooting segments
  std::vector<GantryLogFit> fits;          ///< estimation logs, then validation logs
  GantryParameters plant;                  ///< `known` with the estimates in
  double wall_time_s = 0.0;
  std::vector<FitProblem> problems;  ///< empty: the fit is accepted (identify.h)
  bool failed() const { return !problems.empty(); }
  const ParameterEstimate& parameter(int index) const {
    return parameters[static_cast<std::size_t>(index)];
  }
};

struct GantryIdentificationSummary {
  std::vector<GantryEstimatorResult> estimators;  ///< equation error, then simulation error
  int selected = 0;                               ///< the estimator of the plant block
  std::vector<std::string> notes;
  const GantryEstimatorResult& result() const {
    return estimators[static_cast<std::size_t>(selected)];
  }
  /// The gantry block's estimator failed (GantryEstimatorResult::problems).
  bool failed() const { return result().failed(); }
};

/// Identifies the gantry from its logs. Every log must carry the axes x1, x2, y (in that order,
/// as gantry_log_format of io/log_csv.h reads them). Throws std::invalid_argument for unusable
/// options or logs (wrong axes, no motion); a fit that does not converge or a covariance that
/// cannot be computed is a result.
GantryIdentificationSummary identify_gantry(const std::vector<MotionLog>& estimation,
                                            const std::vector<MotionLog>& validation,
                                            const GantryIdentificationOptions& options);

/// Free-running simulation of the plant from (q0, qd0) with the log's forces held over each
/// sample (`substeps` gantry_rk4_step per sample): carriage positions x1, x2, y at every sample
/// [m] (the first from q0; NaN from where the state stops being finite).
std::array<std::vector<double>, 3> simulate_gantry_log(const GantryParameters& plant,
                                                       const Eigen::Vector3d& q0,
                                                       const Eigen::Vector3d& qd0,
                                                       const MotionLog& log, int substeps);

}  // namespace feedtune
