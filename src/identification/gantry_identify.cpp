#include "identification/gantry_identify.h"

#include "identification/estimation_support.h"
#include "identification/gantry_sensitivity.h"
#include "identification/multiple_shooting.h"
#include "identification/residual_set.h"
#include "identification/sandwich.h"
#include "identification/solver_logging.h"

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace feedtune {

std::string gantry_parameter_name(int index) {
  static const char* names[kGantryMaxParameters] = {"mu_k1_n_s_per_m",
                                                    "mu_k2_n_s_per_m",
                                                    "mu_ky_n_s_per_m",
                                                    "coulomb1_n",
                                                    "coulomb2_n",
                                                    "coulomb_y_n",
                                                    "k_tau_sum_n_m_per_rad",
                                                    "mu_tau_sum_n_m_s_per_rad",
                                                    "m1_kg",
                                                    "m2_kg",
                                                    "m_ca_kg",
                                                    "m_e_kg"};
  return names[index];
}

std::string gantry_parameter_unit(int index) {
  static const char* units[kGantryMaxParameters] = {
      "N s/m", "N s/m", "N s/m", "N", "N", "N", "N m/rad", "N m s/rad", "kg", "kg", "kg", "kg"};
  return units[index];
}

std::array<double, kGantryMaxParameters> gantry_parameter_vector(const GantryParameters& p) {
  return {p.mu_k1,
          p.mu_k2,
          p.mu_ky,
          p.coulomb1,
          p.coulomb2,
          p.coulomb_y,
          p.k_tau1 + p.k_tau2,
          p.mu_tau1 + p.mu_tau2,
          p.m1,
          p.m2,
          p.m_ca,
          p.m_e};
}

std::string validate(const GantryIdentificationOptions& o) {
  const GantryParameters& k = o.known;
  for (const double v :
       {k.m1, k.m2, k.m_ca, k.m_e, k.l_ca, k.w_ca, k.l_e, k.friction_velocity_scale}) {
    if (!(v > 0.0) || !std::isfinite(v))
      return "the known masses, lengths and friction velocity scale must be > 0";
  }
  if (o.substeps < 1) return fmt::format("substeps {} must be >= 1", o.substeps);
  return validate_estimation(o);
}

std::array<std::vector<double>, 3> simulate_gantry_log(const GantryParameters& plant,
                                                       const Eigen::Vector3d& q0,
                                                       const Eigen::Vector3d& qd0,
                                                       const MotionLog& log, int substeps) {
  const auto n = static_cast<std::size_t>(log.samples());
  std::array<std::vector<double>, 3> x;
  for (auto& v : x) v.assign(n, std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d q = q0, qd = qd0;
  const double h = log.sample_time_s / substeps;
  for (std::size_t k = 0; k < n; ++k) {
    if (!q.allFinite() || !qd.allFinite()) break;
    const Eigen::Vector3d carriages = gantry_carriages<double>(plant, q);
    for (int c = 0; c < 3; ++c) x[static_cast<std::size_t>(c)][k] = carriages[c];
    const Eigen::Vector3d force(log.axes[0].force_n[k], log.axes[1].force_n[k],
                                log.axes[2].force_n[k]);
    for (int s = 0; s < substeps; ++s) gantry_rk4_step<double>(plant, q, qd, force, h);
  }
  return x;
}

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

using Parameters = std::array<double, kGantryMaxParameters>;

/// theta = scale exp(phi): every gantry parameter is positive.
template <typename T>
void physical(const T* phi, const double* scale, int p, T* theta) {
  using std::exp;
  for (int i = 0; i < p; ++i) theta[i] = scale[i] * exp(phi[i]);
}

// ---------------------------------------------------------------------------------------
// One log with the equation error's filtered signals.

struct PreparedLog {
  const MotionLog* log = nullptr;
  double ts = 0.0;
  int samples = 0;
  std::vector<Eigen::Vector3d> q, qd, qdd;  ///< of the filtered carriage positions
  std::vector<Eigen::Vector3d> force;       ///< filtered, (F_{k-1} + F_k) / 2
  std::array<std::vector<char>, 3> used;    ///< equation-error samples per carriage
};

PreparedLog prepare(const MotionLog& log, const GantryIdentificationOptions& o) {
  PreparedLog pl;
  pl.log = &log;
  pl.ts = log.sample_time_s;
  pl.samples = log.samples();
  const auto n = static_cast<std::size_t>(pl.samples);
  const double ts = pl.ts, fc = o.filter_cutoff_hz;
  std::array<std::vector<double>, 3> x, f;
  for (std::size_t c = 0; c < 3; ++c) {
    x[c] = zero_phase_lowpass(log.axes[c].position_m, fc, ts);
    f[c] = zero_phase_lowpass(log.axes[c].force_n, fc, ts);
  }
  std::vector<Eigen::Vector3d> q(n);
  for (std::size_t k = 0; k < n; ++k) {
    q[k] = gantry_coordinates<double>(o.known, Eigen::Vector3d(x[0][k], x[1][k], x[2][k]));
  }
  pl.q = q;
  pl.qd.assign(n, Eigen::Vector3d::Zero());
  pl.qdd.assign(n, Eigen::Vector3d::Zero());
  pl.force.assign(n, Eigen::Vector3d::Zero());
  for (std::size_t k = 1; k + 1 < n; ++k) {
    pl.qd[k] = (q[k + 1] - q[k - 1]) / (2.0 * ts);
    pl.qdd[k] = (q[k + 1] - 2.0 * q[k] + q[k - 1]) / (ts * ts);
  }
  if (n >= 2) {
    pl.qd[0] = pl.qd[1];
    pl.qd[n - 1] = pl.qd[n - 2];
  }
  for (std::size_t k = 1; k < n; ++k) {
    for (std::size_t c = 0; c < 3; ++c)
      pl.force[k][static_cast<Eigen::Index>(c)] = 0.5 * (f[c][k - 1] + f[c][k]);
  }
  std::array<std::vector<char>, 3> slow;
  for (auto& s : slow) s.assign(n, 0);
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d xd = gantry_jacobian<double>(o.known, q[k]) * pl.qd[k];
    for (std::size_t c = 0; c < 3; ++c)
      slow[c][k] = std::abs(xd[static_cast<Eigen::Index>(c)]) < o.min_speed_m_per_s;
  }
  for (std::size_t c = 0; c < 3; ++c) pl.used[c] = away_from_slow(slow[c], filter_guard(fc, ts));
  return pl;
}

// ---------------------------------------------------------------------------------------
// Residual functors.

/// Each carriage's residual weighting: its noise scale and the robust loss.
using CarriageTransforms = std::array<ResidualTransform, 3>;

CarriageTransforms carriage_transforms(const GantryIdentificationOptions& o,
                                       const std::array<double, 3>& sigma) {
  CarriageTransforms t;
  for (std::size_t c = 0; c < 3; ++c) {
    t[c] = robust_transform(o.loss, o.loss_threshold);
    t[c].scale = sigma[c];
  }
  return t;
}

/// Equation error over n consecutive samples from `first`: per sample and carriage c, the
/// transformed (F_c - gantry_motor_forces_c) (over sigma_c, then the robust loss), zero where
/// the carriage's sample is not used.
template <int P>
struct EquationErrorChunk {
  const GantryParameters* known;
  const double* scale;
  const PreparedLog* log;
  int first, n;
  const CarriageTransforms* transform;

  template <typename T>
  bool operator()(const T* phi, T* residual) const {
    T theta[kGantryMaxParameters];
    physical(phi, scale, P, theta);
    const GantryParametersT<T> p = gantry_parameters_with(*known, theta, P);
    const Vector3T<T> zero = Vector3T<T>::Zero();
    for (int k = 0; k < n; ++k) {
      const auto s = static_cast<std::size_t>(first + k);
      const bool any = log->used[0][s] || log->used[1][s] || log->used[2][s];
      Vector3T<T> model = zero;
      if (any) {
        model = gantry_motor_forces<T>(p, log->q[s].cast<T>(), log->qd[s].cast<T>(),
                                       log->qdd[s].cast<T>(), zero);
      }
      for (std::size_t c = 0; c < 3; ++c) {
        residual[3 * k + static_cast<int>(c)] =
            log->used[c][s] ? (*transform)[c](T(log->force[s][static_cast<Eigen::Index>(c)] -
                                                model[static_cast<Eigen::Index>(c)]))
                            : T(0.0);
      }
    }
    // A trial step whose exp(phi) overflows is a failed evaluation (Ceres rejects the step)
    // rather than infinite residuals (which Ceres reports at length).
    using std::isfinite;
    for (int i = 0; i < 3 * n; ++i) {
      if (!isfinite(residual[i])) return false;
    }
    return true;
  }
};

/// One multiple-shooting segment as an autodiff functor of (state s = [q, q'], phi): 3 n
/// carriage position residuals (measured minus simulated, transformed), then (with_end) the
/// weighted end state (ShootingCost, estimation_support.h, subtracts the next segment's weighted
/// start from it). As a functor of s alone, the parameters are `held` (physical theta): the
/// free run's initial-state fit.
template <int P>
struct SegmentSimulation {
  const GantryParameters* known;
  const double* scale;
  const MotionLog* log;
  int first, n;
  int substeps;
  const CarriageTransforms* transform;
  bool with_end;
  std::array<double, 6> end_weight;
  const double* held = nullptr;

  // Called with Jets (autodiff), the segment is simulated in doubles with its sensitivities
  // propagated alongside (gantry_sensitivity.h): the same residuals and, to round-off, the same
  // Jacobian as Jets through the dynamics, several times faster.
  template <typename T>
  bool operator()(const T* s, const T* phi, T* residual) const {
    if constexpr (kJetDimension < T >> 0) {
      return simulate_with_sensitivities<P>(s, phi, residual);
    } else {
      T theta[kGantryMaxParameters];
      physical(phi, scale, P, theta);
      return simulate(gantry_parameters_with(*known, theta, P), s, residual);
    }
  }

  template <typename T>
  bool operator()(const T* s, T* residual) const {
    if constexpr (kJetDimension < T >> 0) {
      return simulate_with_sensitivities<0>(s, s, residual);
    } else {
      T theta[kGantryMaxParameters];
      for (int i = 0; i < P; ++i) theta[i] = T(held[i]);
      return simulate(gantry_parameters_with(*known, theta, P), s, residual);
    }
  }

  /// The residuals as Jets of the directions the Jets of s (and, Q = P, of phi) carry; Q = 0:
  /// the parameters are `held` (phi is not read).
  template <int Q, int N>
  bool simulate_with_sensitivities(const ceres::Jet<double, N>* s, const ceres::Jet<double, N>* phi,
                                   ceres::Jet<double, N>* residual) const {
    using Jet = ceres::Jet<double, N>;
    using Direction = Eigen::Matrix<double, N, 1>;
    static_assert(N == 6 + Q, "AutoDiffCostFunction's Jets: one direction per entry of s and phi");
    // The simulation's sensitivities are to (s, theta); dz maps them to the Jets' directions,
    // d theta = theta d phi.
    Eigen::Matrix<double, N, N> dz;
    for (int i = 0; i < 6; ++i) dz.row(i) = s[i].v.transpose();
    double theta[kGantryMaxParameters];
    if constexpr (Q > 0) {
      double phi_value[kGantryMaxParameters];
      for (int i = 0; i < P; ++i) phi_value[i] = phi[i].a;
      physical(phi_value, scale, P, theta);
      for (int i = 0; i < P; ++i) dz.row(6 + i) = theta[i] * phi[i].v.transpose();
    } else {
      for (int i = 0; i < P; ++i) theta[i] = held[i];
    }
    // Ceres seeds each Jet with its own unit direction: then dz is diagonal and mapping the
    // sensitivities a column scaling rather than a product per sample.
    const Eigen::Matrix<double, N, 1> dz_diagonal = dz.diagonal();
    const bool diagonal = (dz - Eigen::Matrix<double, N, N>(dz_diagonal.asDiagonal())).isZero(0.0);
    const GantryParameters p = gantry_parameters_with(*known, theta, P);
    GantrySensitiveMotion<Q> m;
    m.x.q = Eigen::Vector3d(s[0].a, s[1].a, s[2].a);
    m.x.qd = Eigen::Vector3d(s[3].a, s[4].a, s[5].a);
    m.dx.setZero();
    m.dx.template leftCols<6>().setIdentity();
    const double h = log->sample_time_s / substeps;
    for (int k = 0; k < n; ++k) {
      const auto j = static_cast<std::size_t>(first + k);
      // The carriage positions and their sensitivity (d x / d q = J).
      const Eigen::Vector3d x = gantry_carriages(p, m.x.q);
      const Eigen::Matrix<double, 3, 6 + Q> dq =
          gantry_jacobian(p, m.x.q).lazyProduct(m.dx.template topRows<3>());
      const Eigen::Matrix<double, 3, N> dx =
          diagonal ? Eigen::Matrix<double, 3, N>(dq * dz_diagonal.asDiagonal())
                   : Eigen::Matrix<double, 3, N>(dq.lazyProduct(dz));
      for (std::size_t c = 0; c < 3; ++c) {
        const auto e = static_cast<Eigen::Index>(c);
        residual[3 * k + static_cast<int>(c)] = (*transform)[c](
            Jet(log->axes[c].position_m[j] - x[e], Direction(-dx.row(e).transpose())));
      }
      if (k + 1 == n && !with_end) break;
      const Eigen::Vector3d force(log->axes[0].force_n[j], log->axes[1].force_n[j],
                                  log->axes[2].force_n[j]);
      for (int sub = 0; sub < substeps; ++sub) gantry_rk4_step_sensitivity<Q>(p, m, force, h);
    }
    if (with_end) {
      const Eigen::Matrix<double, 6, N> end = m.dx.lazyProduct(dz);
      for (int i = 0; i < 6; ++i) {
        const double w = end_weight[static_cast<std::size_t>(i)];
        const double value = i < 3 ? m.x.q[i] : m.x.qd[i - 3];
        residual[3 * n + i] = Jet(w * value, Direction(w * end.row(i).transpose()));
      }
    }
    // A trial step that makes the segment diverge is a failed evaluation (Ceres rejects it).
    return m.x.q.allFinite() && m.x.qd.allFinite();
  }

  template <typename T>
  bool simulate(const GantryParametersT<T>& p, const T* s, T* residual) const {
    Vector3T<T> q(s[0], s[1], s[2]), qd(s[3], s[4], s[5]);
    const double h = log->sample_time_s / substeps;
    for (int k = 0; k < n; ++k) {
      const auto j = static_cast<std::size_t>(first + k);
      const Vector3T<T> x = gantry_carriages(p, q);
      for (std::size_t c = 0; c < 3; ++c) {
        residual[3 * k + static_cast<int>(c)] =
            (*transform)[c](T(log->axes[c].position_m[j] - x[static_cast<Eigen::Index>(c)]));
      }
      if (k + 1 == n && !with_end) break;
      const Vector3T<T> force(T(log->axes[0].force_n[j]), T(log->axes[1].force_n[j]),
                              T(log->axes[2].force_n[j]));
      for (int sub = 0; sub < substeps; ++sub) gantry_rk4_step<T>(p, q, qd, force, h);
    }
    if (with_end) {
      for (int i = 0; i < 3; ++i) {
        residual[3 * n + i] = end_weight[static_cast<std::size_t>(i)] * q[i];
        residual[3 * n + 3 + i] = end_weight[static_cast<std::size_t>(3 + i)] * qd[i];
      }
    }
    // A trial step that makes the segment diverge is a failed evaluation (Ceres rejects it).
    using std::isfinite;
    for (int i = 0; i < 3; ++i) {
      if (!isfinite(q[i]) || !isfinite(qd[i])) return false;
    }
    return true;
  }
};

// ---------------------------------------------------------------------------------------

/// What an estimator hands on: physical parameters and each estimation log's initial state.
struct Estimate {
  Parameters theta{};
  std::vector<std::array<double, 6>> initial_state;
};

/// Lower bound of every phi: a parameter may fall to 1e-6 of its start, no further (without
/// it, Levenberg-Marquardt crawls towards 0 for as many iterations as it is allowed).
constexpr double kLowerLog = -13.8155;  // log(1e-6)

void bound_below(ceres::Problem& problem, double* phi, int p) {
  for (int i = 0; i < p; ++i) problem.SetParameterLowerBound(phi, i, kLowerLog);
}

/// Parameters that ended at their lower bound: the logs want them at 0 or below (not
/// identifiable from these logs, or negligible), said so in the notes.
std::array<bool, kGantryMaxParameters> at_bound(const double* phi, int p,
                                                std::vector<std::string>& notes,
                                                Estimator estimator) {
  std::array<bool, kGantryMaxParameters> bound{};
  for (int i = 0; i < p; ++i) {
    if (phi[i] < kLowerLog + 1e-3) {
      bound[static_cast<std::size_t>(i)] = true;
      notes.push_back(fmt::format(
          "{}: {} went to its lower bound (1e-6 of its start): the logs do not identify it "
          "(or it is negligible); its interval is [0, estimate + t se] in the parameter "
          "itself",
          to_string(estimator), gantry_parameter_name(i)));
    }
  }
  return bound;
}

/// Every reason the fit is not accepted (FitProblem), after its covariance.
void collect_problems(GantryEstimatorResult& out, int p,
                      const std::array<bool, kGantryMaxParameters>& bound,
                      const SandwichResult& cov) {
  add_solver_problem(out.solver, out.problems);
  for (int i = 0; i < p; ++i) {
    if (!bound[static_cast<std::size_t>(i)]) continue;
    out.problems.push_back(
        {"at_bound",
         {gantry_parameter_name(i)},
         fmt::format("{} ended at its lower bound (1e-6 of its start): the logs want it at 0 or "
                     "below, or do not determine it",
                     gantry_parameter_name(i))});
  }
  for (const FitProblem& problem : cov.information.problems) out.problems.push_back(problem);
  add_estimate_problems(out.parameters, out.covariance, out.problems);
}

/// Every gantry parameter is positive: the interval of log theta, or [0, theta + t se] at the
/// lower bound.
IntervalScale interval_scale(const ParameterEstimate& p) {
  return p.fixed ? IntervalScale::kFromZero : IntervalScale::kLog;
}

/// Estimates and intervals: theta exp(+-t se / theta), the interval of log theta (positive); at
/// the lower bound, [0, theta + t se].
void fill_parameters(GantryEstimatorResult& out, const Estimate& e, const SandwichResult& cov,
                     int p, const std::array<bool, kGantryMaxParameters>& bound,
                     const GantryParameters& known) {
  out.parameters.clear();
  for (int i = 0; i < p; ++i) {
    ParameterEstimate pe;
    pe.name = gantry_parameter_name(i);
    pe.unit = gantry_parameter_unit(i);
    pe.value = e.theta[static_cast<std::size_t>(i)];
    pe.fixed = bound[static_cast<std::size_t>(i)];
    const double nan = std::numeric_limits<double>::quiet_NaN();
    pe.standard_error = cov.report.available ? std::sqrt(std::max(0.0, cov.covariance(i, i))) : nan;
    pe.standard_error_white =
        cov.report.available ? std::sqrt(std::max(0.0, cov.covariance_white(i, i))) : nan;
    pe.standard_error_sandwich = pe.standard_error;
    set_interval(pe, cov.report.quantile, interval_scale(pe));
    out.parameters.push_back(pe);
  }
  out.plant = gantry_parameters_with(known, e.theta.data(), p);
}

/// The given plant's parameters, where > 0, else the assumed defaults (GantryParameters{}):
/// the fallback of a start that is not positive.
Parameters reference_values(const GantryParameters& given) {
  Parameters v = gantry_parameter_vector(given);
  const Parameters assumed = gantry_parameter_vector(GantryParameters{});
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!(v[i] > 0.0)) v[i] = assumed[i];
  }
  return v;
}

/// Scales of phi (theta = scale exp(phi), phi = 0 at the start): the start, or the given plant's
/// value where the start is below 1e-3 of it (a parameter the equation error put at its bound):
/// near 0 the cost is flat in log theta and the solver would never leave.
Parameters start_scale(const Parameters& theta, int p, const GantryParameters& given) {
  const Parameters reference = reference_values(given);
  Parameters scale{};
  for (int i = 0; i < p; ++i) {
    const auto u = static_cast<std::size_t>(i);
    scale[u] = theta[u] >= 1e-3 * reference[u] ? theta[u] : reference[u];
  }
  return scale;
}

/// The residual set's log lengths.
std::vector<int> log_samples(const std::vector<PreparedLog>& logs) {
  std::vector<int> samples;
  for (const PreparedLog& log : logs) samples.push_back(log.samples);
  return samples;
}

/// Per-carriage figures as the results carry them.
template <typename T>
std::array<T, 3> per_carriage(const std::vector<T>& v) {
  return {v[0], v[1], v[2]};
}

std::array<double, 3> carriage_scales(const ResidualSet& r, double floor) {
  return per_carriage(robust_scales(r, floor));
}

/// The sandwich's input shared by both estimators: theta's p columns of `columns`; every gantry
/// parameter is positive, theta = scale exp(phi), so d theta / d phi = theta; none is held.
SandwichInput sandwich_input(int p, int columns, std::vector<ResidualBlock> blocks,
                             const ResidualSet& residuals, const Parameters& theta,
                             const GantryIdentificationOptions& o) {
  SandwichInput si;
  si.p = p;
  si.columns = columns;
  si.blocks = std::move(blocks);
  si.residuals = &residuals;
  si.theta_per_phi.assign(theta.begin(), theta.begin() + p);
  si.held.assign(static_cast<std::size_t>(p), 0);
  si.confidence = o.confidence;
  si.threads = o.threads;
  si.name = gantry_parameter_name;
  return si;
}

// ---------------------------------------------------------------------------------------
// (a) Equation error.

/// The model's motor forces at one sample for physical parameters theta (double).
Eigen::Vector3d model_forces(const GantryParameters& known, const Parameters& theta, int p,
                             const PreparedLog& log, std::size_t k) {
  const GantryParameters g = gantry_parameters_with(known, theta.data(), p);
  return gantry_motor_forces<double>(g, log.q[k], log.qd[k], log.qdd[k], Eigen::Vector3d::Zero());
}

/// Weighted closed-form least squares of the (linear) equation error: the regressor of
/// parameter i is the force of theta = e_i minus the force of theta = 0.
template <int P>
Parameters least_squares(const std::vector<PreparedLog>& logs, const GantryIdentificationOptions& o,
                         const std::array<double, 3>& weight) {
  Eigen::Matrix<double, P, P> normal = Eigen::Matrix<double, P, P>::Zero();
  Eigen::Matrix<double, P, 1> rhs = Eigen::Matrix<double, P, 1>::Zero();
  for (const PreparedLog& log : logs) {
    for (std::size_t k = 0; k < static_cast<std::size_t>(log.samples); ++k) {
      if (!log.used[0][k] && !log.used[1][k] && !log.used[2][k]) continue;
      Parameters theta{};
      const Eigen::Vector3d base = model_forces(o.known, theta, P, log, k);
      Eigen::Matrix<double, 3, P> regressor;
      for (int i = 0; i < P; ++i) {
        theta.fill(0.0);
        theta[static_cast<std::size_t>(i)] = 1.0;
        regressor.col(i) = model_forces(o.known, theta, P, log, k) - base;
      }
      for (std::size_t c = 0; c < 3; ++c) {
        if (!log.used[c][k]) continue;
        const auto ci = static_cast<Eigen::Index>(c);
        const Eigen::Matrix<double, P, 1> x = regressor.row(ci).transpose();
        normal += weight[c] * x * x.transpose();
        rhs += weight[c] * x * (log.force[k][ci] - base[ci]);
      }
    }
  }
  const Eigen::Matrix<double, P, 1> solution = normal.ldlt().solve(rhs);
  Parameters theta{};
  for (int i = 0; i < P; ++i) theta[static_cast<std::size_t>(i)] = solution(i);
  return theta;
}

/// Equation-error residuals (raw, N) of every log at theta, with their presence.
void equation_residuals(const std::vector<PreparedLog>& logs, const GantryIdentificationOptions& o,
                        const Parameters& theta, int p, ResidualSet& residuals) {
  residuals.reset(log_samples(logs), 3, 0);
  auto& raw = residuals.raw;
  for (std::size_t l = 0; l < logs.size(); ++l) {
    const PreparedLog& log = logs[l];
    const auto n = static_cast<std::size_t>(log.samples);
    for (std::size_t c = 0; c < 3; ++c) residuals.present[l][c] = log.used[c];
    for (std::size_t k = 0; k < n; ++k) {
      if (!log.used[0][k] && !log.used[1][k] && !log.used[2][k]) continue;
      const Eigen::Vector3d f = model_forces(o.known, theta, p, log, k);
      for (std::size_t c = 0; c < 3; ++c) {
        if (log.used[c][k])
          raw[l][c][k] =
              log.force[k][static_cast<Eigen::Index>(c)] - f[static_cast<Eigen::Index>(c)];
      }
    }
  }
}

template <int P>
Estimate equation_error(const std::vector<PreparedLog>& logs, const GantryIdentificationOptions& o,
                        GantryEstimatorResult& out, std::vector<std::string>& notes) {
  const auto start = Clock::now();
  out.estimator = Estimator::kEquationError;
  out.residual_unit = std::string(1, 'N');  // not = "N": a GCC 12 -Wrestrict false positive
  std::array<int, 3> used_per_carriage{};
  for (const PreparedLog& log : logs) {
    for (std::size_t c = 0; c < 3; ++c) {
      used_per_carriage[c] +=
          static_cast<int>(std::count(log.used[c].begin(), log.used[c].end(), 1));
    }
  }
  for (std::size_t c = 0; c < 3; ++c) {
    if (used_per_carriage[c] < 10 * P) {
      throw std::invalid_argument(
          fmt::format("carriage {}: only {} samples are usable for the equation error (it barely "
                      "moves faster than {} m/s away "
                      "from the ends): the logs do not excite the gantry (log a faster motion, or "
                      "lower --min-speed)",
                      kGantryCarriages[c], used_per_carriage[c], o.min_speed_m_per_s));
    }
  }

  // Start: least squares, its residual scales, then the weighted least squares.
  ResidualSet residuals;
  Parameters theta = least_squares<P>(logs, o, {1.0, 1.0, 1.0});
  const Parameters given = reference_values(o.known);
  const auto clean = [&](Parameters& t, bool report) {
    for (int i = 0; i < P; ++i) {
      auto& v = t[static_cast<std::size_t>(i)];
      if (!(v > 0.0) || !std::isfinite(v)) {
        if (report) {
          notes.push_back(fmt::format(
              "equation error: the least-squares start of {} was {:.4g}; started from {:.4g} "
              "(the given plant's) instead",
              gantry_parameter_name(i), v, given[static_cast<std::size_t>(i)]));
        }
        v = given[static_cast<std::size_t>(i)];
      }
    }
  };
  clean(theta, false);
  equation_residuals(logs, o, theta, P, residuals);
  std::array<double, 3> sigma = carriage_scales(residuals, kForceNoiseFloor_n);
  theta = least_squares<P>(
      logs, o,
      {1.0 / (sigma[0] * sigma[0]), 1.0 / (sigma[1] * sigma[1]), 1.0 / (sigma[2] * sigma[2])});
  clean(theta, true);
  equation_residuals(logs, o, theta, P, residuals);
  sigma = carriage_scales(residuals, kForceNoiseFloor_n);

  const Parameters scale = start_scale(theta, P, o.known);
  Parameters phi{};
  CarriageTransforms transform = carriage_transforms(o, sigma);
  ceres::Problem problem;
  std::vector<ResidualBlock> blocks;
  constexpr int kChunk = 500;
  for (std::size_t l = 0; l < logs.size(); ++l) {
    for (int first = 0; first < logs[l].samples; first += kChunk) {
      const int n = std::min(kChunk, logs[l].samples - first);
      auto* cost = new ceres::AutoDiffCostFunction<EquationErrorChunk<P>, ceres::DYNAMIC, P>(
          new EquationErrorChunk<P>{&o.known, scale.data(), &logs[l], first, n, &transform}, 3 * n);
      problem.AddResidualBlock(cost, nullptr, phi.data());
      blocks.push_back(ResidualBlock{cost, {phi.data()}, {0}, static_cast<int>(l), 3 * n, first});
    }
  }
  bound_below(problem, phi.data(), P);
  Estimate estimate;
  const auto residuals_now = [&] {
    physical(phi.data(), scale.data(), P, estimate.theta.data());
    equation_residuals(logs, o, estimate.theta, P, residuals);
  };
  solve_with_loss(
      problem, identification_solver_options(o.equation_error_iterations, o.threads, false), o.loss,
      [&] {
        residuals_now();
        transform = carriage_transforms(o, carriage_scales(residuals, kForceNoiseFloor_n));
      },
      out.solver, "gantry, equation error", o.progress);
  residuals_now();
  for (std::size_t c = 0; c < 3; ++c) out.noise_scale[c] = transform[c].scale;
  const std::array<bool, kGantryMaxParameters> bound =
      at_bound(phi.data(), P, notes, out.estimator);

  SandwichInput ci = sandwich_input(P, P, std::move(blocks), residuals, estimate.theta, o);
  ci.free_parameters = P;
  // The filtered residual rings (negative lobes) over a few cutoff periods: blocks span them.
  ci.minimum_block = static_cast<int>(std::ceil(4.0 / (o.filter_cutoff_hz * logs[0].ts)));
  const SandwichResult cov = sandwich(ci);
  out.covariance = cov.report;
  fill_parameters(out, estimate, cov, P, bound, o.known);
  collect_problems(out, P, bound, cov);

  // Whiteness at the filter's bandwidth: the residual decimated to 2 fc.
  const int stride =
      std::max(1, static_cast<int>(std::floor(1.0 / (2.0 * o.filter_cutoff_hz * logs[0].ts))));
  out.whiteness = per_carriage(whiteness(residuals, o.whiteness_lags, stride));
  out.residual_rms = per_carriage(rms_present(residuals, out.samples_used));
  out.wall_time_s = seconds_since(start);
  return estimate;
}

// ---------------------------------------------------------------------------------------
// (b) Simulation error by multiple shooting.

std::array<double, 6> state_at(const PreparedLog& log, std::size_t k) {
  return {log.q[k][0], log.q[k][1], log.q[k][2], log.qd[k][0], log.qd[k][1], log.qd[k][2]};
}

/// Measured minus simulated carriage positions (raw, m) over one segment from `state`.
void segment_residuals(const GantryParameters& plant, const MotionLog& log, int first, int n,
                       int substeps, const std::array<double, 6>& state,
                       std::vector<std::vector<double>>& raw) {
  Eigen::Vector3d q(state[0], state[1], state[2]), qd(state[3], state[4], state[5]);
  const double h = log.sample_time_s / substeps;
  for (int k = 0; k < n; ++k) {
    const auto j = static_cast<std::size_t>(first + k);
    const Eigen::Vector3d x = gantry_carriages<double>(plant, q);
    for (std::size_t c = 0; c < 3; ++c)
      raw[c][j] = log.axes[c].position_m[j] - x[static_cast<Eigen::Index>(c)];
    const Eigen::Vector3d force(log.axes[0].force_n[j], log.axes[1].force_n[j],
                                log.axes[2].force_n[j]);
    for (int s = 0; s < substeps; ++s) gantry_rk4_step<double>(plant, q, qd, force, h);
  }
}

template <int P>
Estimate simulation_error(const std::vector<PreparedLog>& logs, const Estimate& start_estimate,
                          const GantryIdentificationOptions& o, GantryEstimatorResult& out,
                          std::vector<std::string>& notes) {
  const auto start = Clock::now();
  out.estimator = Estimator::kSimulationError;
  out.residual_unit = std::string(1, 'm');
  const Parameters scale = start_scale(start_estimate.theta, P, o.known);
  Parameters phi{};

  std::vector<double> sample_times;
  for (const PreparedLog& log : logs) sample_times.push_back(log.ts);
  ShootingLayout<6> layout = shooting_layout<6>(
      log_samples(logs), sample_times, o.segment_s,
      [&](std::size_t l, int k) { return state_at(logs[l], static_cast<std::size_t>(k)); });
  out.segments = static_cast<int>(layout.segments.size());

  ResidualSet residuals;
  const auto raw_residuals = [&] {
    Parameters theta{};
    physical(phi.data(), scale.data(), P, theta.data());
    const GantryParameters plant = gantry_parameters_with(o.known, theta.data(), P);
    residuals.reset(log_samples(logs), 3, 1);
    for (const auto& s : layout.segments) {
      segment_residuals(plant, *logs[static_cast<std::size_t>(s.log)].log, s.first, s.length,
                        o.substeps, layout.states[s.state],
                        residuals.raw[static_cast<std::size_t>(s.log)]);
    }
  };
  // The segment functors for carriage noise scales sigma. Defects in noise scales: positions at
  // the carriages (Theta times L_ca / 2), velocities times the segment's duration.
  CarriageTransforms transform;
  const auto functors = [&](const std::array<double, 3>& sigma) {
    const double w = o.continuity_weight / std::min({sigma[0], sigma[1], sigma[2]}),
                 arm = 0.5 * o.known.l_ca;
    std::vector<SegmentSimulation<P>> list;
    for (std::size_t j = 0; j < layout.segments.size(); ++j) {
      const auto& s = layout.segments[j];
      const PreparedLog& log = logs[static_cast<std::size_t>(s.log)];
      const double duration = s.length * log.ts;
      const std::array<double, 6> weight = {
          w, w * arm, w, w * duration, w * arm * duration, w * duration};
      list.push_back(SegmentSimulation<P>{&o.known, scale.data(), log.log, s.first, s.length,
                                          o.substeps, &transform, layout.has_next(j), weight});
    }
    return list;
  };
  raw_residuals();
  const std::array<double, 3> sigma = carriage_scales(residuals, kPositionNoiseFloor_m);
  transform = carriage_transforms(o, sigma);
  const std::vector<SegmentSimulation<P>> segment_functors = functors(sigma);

  ceres::Problem problem;
  std::vector<ResidualBlock> blocks;
  for (std::size_t j = 0; j < layout.segments.size(); ++j) {
    const SegmentSimulation<P>& functor = segment_functors[j];
    blocks.push_back(add_shooting_block<SegmentSimulation<P>, 6, P>(
        problem, layout, j, functor, 3 * functor.n, functor.end_weight, phi.data()));
  }
  bound_below(problem, phi.data(), P);
  // With a loss, the continuity weights stay those of the first scales (they only need to be
  // large).
  solve_with_loss(
      problem, identification_solver_options(o.simulation_error_iterations, o.threads, true),
      o.loss,
      [&] {
        raw_residuals();
        transform = carriage_transforms(o, carriage_scales(residuals, kPositionNoiseFloor_m));
      },
      out.solver, "gantry, simulation error", o.progress);
  raw_residuals();
  for (std::size_t c = 0; c < 3; ++c) out.noise_scale[c] = transform[c].scale;
  const std::array<bool, kGantryMaxParameters> bound =
      at_bound(phi.data(), P, notes, out.estimator);

  Estimate estimate;
  physical(phi.data(), scale.data(), P, estimate.theta.data());
  estimate.initial_state = layout.initial_states();
  SandwichInput ci =
      sandwich_input(P, layout.columns(P), std::move(blocks), residuals, estimate.theta, o);
  ci.free_parameters = layout.fitted(P);
  const SandwichResult cov = sandwich(ci);
  out.covariance = cov.report;
  fill_parameters(out, estimate, cov, P, bound, o.known);
  collect_problems(out, P, bound, cov);
  out.whiteness = per_carriage(whiteness(residuals, o.whiteness_lags, 1));
  out.residual_rms = per_carriage(rms_present(residuals, out.samples_used));
  out.wall_time_s = seconds_since(start);
  return estimate;
}

// ---------------------------------------------------------------------------------------
// Fit of the free-running model.

/// Least-squares initial state over the first segment of a log, the parameters held (the Jets
/// carry the 6 state derivatives only).
template <int P>
std::array<double, 6> fit_initial_state(const PreparedLog& log, const Parameters& theta,
                                        const GantryIdentificationOptions& o) {
  std::array<double, 6> state = state_at(log, 0);
  const int n = std::min(log.samples, segment_samples(o.segment_s, log.ts));
  // One noise scale of 1 um, no loss: only the shape of the cost matters here.
  CarriageTransforms micrometre;
  for (ResidualTransform& t : micrometre) t.scale = 1e-6;
  SegmentSimulation<P> functor{&o.known,   nullptr,     log.log, 0, n,
                               o.substeps, &micrometre, false,   {}};
  functor.held = theta.data();
  ceres::Problem problem;
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SegmentSimulation<P>, ceres::DYNAMIC, 6>(
                               new SegmentSimulation<P>(functor), 3 * n),
                           nullptr, state.data());
  ceres::Solver::Summary summary;
  ceres::Solve(identification_solver_options(20, 1, false), &problem, &summary);
  return state;
}

template <int P>
GantryLogFit free_run_fit(const PreparedLog& log, const Estimate& e,
                          const std::array<double, 6>* state, bool held_out,
                          const GantryIdentificationOptions& o) {
  GantryLogFit fit;
  fit.file = log.log->file;
  fit.held_out = held_out;
  fit.samples = log.samples;
  const std::array<double, 6> s = state ? *state : fit_initial_state<P>(log, e.theta, o);
  const GantryParameters plant = gantry_parameters_with(o.known, e.theta.data(), P);
  fit.simulated_position_m =
      simulate_gantry_log(plant, Eigen::Vector3d(s[0], s[1], s[2]),
                          Eigen::Vector3d(s[3], s[4], s[5]), *log.log, o.substeps);
  const std::array<std::vector<double>, 3>& x = fit.simulated_position_m;
  for (std::size_t c = 0; c < 4; ++c) {
    std::vector<double> measured, simulated;
    if (c < 3) {
      measured = log.log->axes[c].position_m;
      simulated = x[c];
    } else {
      for (std::size_t k = 0; k < x[0].size(); ++k) {
        measured.push_back(log.log->axes[0].position_m[k] - log.log->axes[1].position_m[k]);
        simulated.push_back(x[0][k] - x[1][k]);
      }
    }
    fit.fit_percent[c] = fit_percent(measured, simulated);
    double ss = 0.0;
    for (std::size_t k = 0; k < measured.size(); ++k)
      ss += (measured[k] - simulated[k]) * (measured[k] - simulated[k]);
    fit.rms_error_m[c] =
        std::sqrt(ss / static_cast<double>(std::max<std::size_t>(1, measured.size())));
  }
  return fit;
}

template <int P>
void identify_with(const std::vector<PreparedLog>& estimation,
                   const std::vector<PreparedLog>& validation, const GantryIdentificationOptions& o,
                   GantryIdentificationSummary& summary) {
  GantryEstimatorResult eq;
  const Estimate eq_estimate = equation_error<P>(estimation, o, eq, summary.notes);
  for (const PreparedLog& log : estimation)
    eq.fits.push_back(free_run_fit<P>(log, eq_estimate, nullptr, false, o));
  for (const PreparedLog& log : validation)
    eq.fits.push_back(free_run_fit<P>(log, eq_estimate, nullptr, true, o));
  note_equation_error_intervals(eq.covariance,
                                std::all_of(eq.whiteness.begin(), eq.whiteness.end(),
                                            [](const WhitenessTest& w) { return w.white(); }));
  summary.estimators.push_back(eq);
  if (o.estimator == Estimator::kEquationError) return;

  GantryEstimatorResult sim;
  const Estimate sim_estimate = simulation_error<P>(estimation, eq_estimate, o, sim, summary.notes);
  for (std::size_t l = 0; l < estimation.size(); ++l) {
    sim.fits.push_back(
        free_run_fit<P>(estimation[l], sim_estimate, &sim_estimate.initial_state[l], false, o));
  }
  for (const PreparedLog& log : validation)
    sim.fits.push_back(free_run_fit<P>(log, sim_estimate, nullptr, true, o));
  const bool white = std::all_of(sim.whiteness.begin(), sim.whiteness.end(),
                                 [](const WhitenessTest& w) { return w.white(); });
  add_systematic_component(sim.parameters, sim.covariance, eq.parameters, white,
                           [&](int i) { return interval_scale(sim.parameter(i)); });
  summary.estimators.push_back(sim);
}

}  // namespace

GantryIdentificationSummary identify_gantry(const std::vector<MotionLog>& estimation,
                                            const std::vector<MotionLog>& validation,
                                            const GantryIdentificationOptions& o) {
  if (const std::string err = validate(o); !err.empty()) throw std::invalid_argument(err);
  if (estimation.empty())
    throw std::invalid_argument("gantry identification needs at least one estimation log");
  ensure_solver_logging();
  const auto check = [&](const MotionLog& log) {
    bool carriages = log.axes.size() == 3;
    for (std::size_t c = 0; carriages && c < 3; ++c)
      carriages = log.axes[c].axis == kGantryCarriages[c];
    if (!carriages) {
      throw std::invalid_argument(fmt::format(
          "{}: a gantry log carries the carriages x1, x2, y (pos_x1, force_x1, ...), in that order",
          log.file));
    }
    if (log.samples() < 3 || !(log.sample_time_s > 0.0)) {
      throw std::invalid_argument(fmt::format("{}: too short to identify from", log.file));
    }
  };
  for (const MotionLog& log : estimation) check(log);
  for (const MotionLog& log : validation) check(log);

  GantryIdentificationSummary summary;
  for (const auto& logs : {std::cref(estimation), std::cref(validation)}) {
    for (const MotionLog& log : logs.get()) {
      for (const std::string& note : log.notes) summary.notes.push_back(log.file + ": " + note);
    }
  }
  summary.notes.push_back(
      "only the sums k_tau1 + k_tau2 and mu_tau1 + mu_tau2 enter the dynamics: the sums are "
      "fitted, the gantry block "
      "carries each half as sum / 2");
  if (o.estimate_masses) {
    summary.notes.push_back(
        "masses estimated: the total m1 + m2 + m_ca + m_e (X) and m_e (Y) are excited directly; m1 "
        "- m2 and m_ca "
        "against m1 + m2 only through the small yaw Theta (see their intervals and correlations)");
  }
  std::vector<PreparedLog> est, val;
  for (const MotionLog& log : estimation) est.push_back(prepare(log, o));
  for (const MotionLog& log : validation) val.push_back(prepare(log, o));
  if (o.estimate_masses) {
    identify_with<kGantryMaxParameters>(est, val, o, summary);
  } else {
    identify_with<kGantryFrictionParameters>(est, val, o, summary);
  }
  summary.selected = static_cast<int>(summary.estimators.size()) - 1;
  return summary;
}

}  // namespace feedtune
