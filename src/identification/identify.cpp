#include "identification/identify.h"

#include "identification/estimation_support.h"
#include "identification/multiple_shooting.h"
#include "identification/residual_set.h"
#include "identification/sandwich.h"
#include "identification/solver_logging.h"
#include "identification/statistics.h"

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace feedtune {

const char* to_string(Estimator estimator) {
  return estimator == Estimator::kEquationError ? "equation_error" : "simulation_error";
}

const char* to_string(SolverTermination termination) {
  switch (termination) {
    case SolverTermination::kNotRun: return "NOT_RUN";
    case SolverTermination::kConvergence: return "CONVERGENCE";
    case SolverTermination::kNoConvergence: return "NO_CONVERGENCE";
    case SolverTermination::kFailure: return "FAILURE";
    case SolverTermination::kUserSuccess: return "USER_SUCCESS";
    case SolverTermination::kUserFailure: return "USER_FAILURE";
  }
  return "?";
}

const char* to_string(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
  }
  return "unknown";
}

std::string parameter_name(int index) {
  static const char* names[kMaxModelParameters] = {"mass_kg", "viscous_n_s_per_m", "coulomb_n",
                                                   "bias_n", "stribeck_n"};
  return names[index];
}

std::string parameter_unit(int index) {
  static const char* units[kMaxModelParameters] = {"kg", "N s/m", "N", "N", "N"};
  return units[index];
}

std::string validate(const IdentificationOptions& o) {
  if (o.model.friction.shape == FrictionShape::kSmooth &&
      !(o.model.friction.velocity_scale > 0.0)) {
    return fmt::format("friction velocity scale {} m/s must be > 0",
                       o.model.friction.velocity_scale);
  }
  if (o.model.stribeck && !(o.model.stribeck_velocity_m_per_s > 0.0)) {
    return fmt::format("Stribeck velocity {} m/s must be > 0", o.model.stribeck_velocity_m_per_s);
  }
  if (o.model.substeps < 1) return fmt::format("substeps {} must be >= 1", o.model.substeps);
  return validate_estimation(o);
}

std::pair<MotionLog, MotionLog> split_log(const MotionLog& log, double tail_fraction) {
  const auto n = static_cast<std::size_t>(log.samples());
  const auto tail = static_cast<std::size_t>(std::llround(tail_fraction * static_cast<double>(n)));
  const std::size_t head = n - std::min(tail, n);
  MotionLog a = log, b = log;
  const auto cut = [](auto& v, std::size_t from, std::size_t to) {
    if (v.empty()) return;
    v = std::decay_t<decltype(v)>(v.begin() + static_cast<std::ptrdiff_t>(from),
                                  v.begin() + static_cast<std::ptrdiff_t>(to));
  };
  cut(a.time_s, 0, head);
  cut(b.time_s, head, n);
  cut(a.lines, 0, head);
  cut(b.lines, head, n);
  for (std::size_t i = 0; i < log.axes.size(); ++i) {
    cut(a.axes[i].position_m, 0, head);
    cut(a.axes[i].force_n, 0, head);
    cut(a.axes[i].velocity_m_per_s, 0, head);
    cut(b.axes[i].position_m, head, n);
    cut(b.axes[i].force_n, head, n);
    cut(b.axes[i].velocity_m_per_s, head, n);
  }
  b.file = log.file + fmt::format(" (last {:.3g}%)", 100.0 * tail_fraction);
  a.notes.clear();
  b.notes.clear();
  return {a, b};
}

std::vector<double> simulate_model(const AxisModelOptions& model, const double* theta, double q0,
                                   double v0, const std::vector<double>& force, double ts) {
  std::vector<double> q(force.size());
  double qk = q0, vk = v0;
  for (std::size_t k = 0; k < force.size(); ++k) {
    q[k] = qk;
    if (!std::isfinite(qk)) {
      std::fill(q.begin() + static_cast<std::ptrdiff_t>(k), q.end(),
                std::numeric_limits<double>::quiet_NaN());
      break;
    }
    model_step(model, theta, force[k], ts, qk, vk);
  }
  return q;
}

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// ---------------------------------------------------------------------------------------
// Parameterisation. Ceres sees phi: the positive parameters (m, c, L, S) are
// scale * exp(phi), the bias is scale * phi, so every phi is near 0 or 1 and the physical
// parameters stay positive without bounds (Ceres' bounded trust region would spend one more
// Jacobian per iteration on its projected line search). A scale of 0 pins a parameter at 0.

inline bool is_positive_parameter(int i) { return i != kBiasIndex; }

template <int P, typename T>
void physical(const T* phi, const double* scale, T* out) {
  using std::exp;
  for (int i = 0; i < kMaxModelParameters; ++i) {
    if (i >= P)
      out[i] = T(0.0);
    else if (is_positive_parameter(i))
      out[i] = scale[i] * exp(phi[i]);
    else
      out[i] = scale[i] * phi[i];
  }
}

/// Measured minus simulated positions over n samples from the state s = (q, q') with the
/// recorded force held over each sample; (q, v) return the state after the last step
/// (taken only when `step_last`).
template <typename T>
void shoot(const AxisModelOptions& model, const T* p, const ResidualTransform& transform,
           const double* position, const double* force, int n, double ts, const T* s, T* residual,
           T& q, T& v, bool step_last) {
  q = s[0];
  v = s[1];
  for (int k = 0; k < n; ++k) {
    residual[k] = transform(T(position[k] - q));
    if (k + 1 < n || step_last) model_step(model, p, force[k], ts, q, v);
  }
}

/// Equation error over n consecutive used samples: tau_k - model_force(v_k, a_k).
template <int P>
struct EquationErrorChunk {
  const AxisModelOptions* model;
  const double* scale;
  const ResidualTransform* transform;
  const double* velocity;
  const double* acceleration;
  const double* force;
  int n;

  template <typename T>
  bool operator()(const T* phi, T* residual) const {
    T p[kMaxModelParameters];
    physical<P>(phi, scale, p);
    for (int k = 0; k < n; ++k) {
      residual[k] =
          (*transform)(T(force[k] - model_force(*model, p, T(velocity[k]), T(acceleration[k]))));
    }
    return true;
  }
};

/// One multiple-shooting segment as an autodiff functor of (s, phi): n position residuals,
/// then (with_end) the weighted end state (w q_end, w t_v v_end); ShootingCost subtracts the
/// next segment's weighted start from those two.
template <int P>
struct SegmentSimulation {
  const AxisModelOptions* model;
  const double* scale;
  const ResidualTransform* transform;
  const double* position;
  const double* force;
  int n;
  double ts;
  bool with_end;
  double weight_q;  ///< continuity weight / noise scale [1/m]
  double weight_v;  ///< weight_q x velocity time [s/m]

  template <typename T>
  bool operator()(const T* s, const T* phi, T* residual) const {
    T p[kMaxModelParameters];
    physical<P>(phi, scale, p);
    T q, v;
    shoot(*model, p, *transform, position, force, n, ts, s, residual, q, v, with_end);
    if (with_end) {
      residual[n] = weight_q * q;
      residual[n + 1] = weight_v * v;
    }
    return true;
  }
};

/// The same segment with the parameters fixed (physical, doubles): the state alone is fitted.
struct SegmentState {
  const AxisModelOptions* model;
  std::array<double, kMaxModelParameters> p;
  const ResidualTransform* transform;
  const double* position;
  const double* force;
  int n;
  double ts;

  template <typename T>
  bool operator()(const T* s, T* residual) const {
    T pt[kMaxModelParameters];
    for (int i = 0; i < kMaxModelParameters; ++i) pt[i] = T(p[static_cast<std::size_t>(i)]);
    T q, v;
    shoot(*model, pt, *transform, position, force, n, ts, s, residual, q, v, false);
    return true;
  }
};

// ---------------------------------------------------------------------------------------
// One axis of one log, with the equation error's filtered signals.

struct LogAxis {
  const MotionLog* log = nullptr;
  const AxisRecord* record = nullptr;
  double ts = 0.0;
  std::vector<double> velocity, acceleration, force;  // filtered, aligned, full length
  std::vector<char> used;                             // equation-error samples
  int samples() const { return static_cast<int>(record->position_m.size()); }
};

LogAxis prepare(const MotionLog& log, std::size_t axis, const IdentificationOptions& o) {
  LogAxis la;
  la.log = &log;
  la.record = &log.axes[axis];
  la.ts = log.sample_time_s;
  const std::size_t n = la.record->position_m.size();
  const double ts = la.ts;
  const double fc = o.filter_cutoff_hz;
  const std::vector<double> tau = zero_phase_lowpass(la.record->force_n, fc, ts);
  la.velocity.assign(n, 0.0);
  la.acceleration.assign(n, 0.0);
  la.force.assign(n, 0.0);
  if (o.use_velocity && !la.record->velocity_m_per_s.empty()) {
    const std::vector<double> v = zero_phase_lowpass(la.record->velocity_m_per_s, fc, ts);
    for (std::size_t k = 1; k + 1 < n; ++k) {
      la.velocity[k] = v[k];
      la.acceleration[k] = (v[k + 1] - v[k - 1]) / (2.0 * ts);
    }
  } else {
    const std::vector<double> q = zero_phase_lowpass(la.record->position_m, fc, ts);
    for (std::size_t k = 1; k + 1 < n; ++k) {
      la.velocity[k] = (q[k + 1] - q[k - 1]) / (2.0 * ts);
      la.acceleration[k] = (q[k + 1] - 2.0 * q[k] + q[k - 1]) / (ts * ts);
    }
  }
  if (n >= 2) {
    la.velocity[0] = la.velocity[1];
    la.velocity[n - 1] = la.velocity[n - 2];
  }
  for (std::size_t k = 1; k < n; ++k) la.force[k] = 0.5 * (tau[k - 1] + tau[k]);

  std::vector<char> slow(n, 0);
  for (std::size_t k = 0; k < n; ++k)
    slow[k] = std::abs(la.velocity[k]) < o.min_speed_m_per_s ? 1 : 0;
  la.used = away_from_slow(slow, filter_guard(fc, ts));
  return la;
}

// ---------------------------------------------------------------------------------------

/// What an estimator hands on: the estimate and the per-log state at each log's start.
struct AxisEstimate {
  std::array<double, kMaxModelParameters> theta{};   ///< physical
  std::vector<std::array<double, 2>> initial_state;  ///< per estimation log, when known
};

/// Positive parameters get the interval of log theta (while positive), the bias a linear one.
IntervalScale interval_scale(int i, double value) {
  return is_positive_parameter(i) && value > 0.0 ? IntervalScale::kLog : IntervalScale::kLinear;
}

/// Estimates and intervals from the covariance. Positive parameters get the interval of the
/// log parameter phi, theta exp(+-t se_phi) (se_phi = se_theta / theta: positive, and the
/// same as theta +- t se_theta to first order); the bias gets theta +- t se_theta.
void fill_parameters(AxisIdentification& out, const AxisEstimate& e, const SandwichResult& cov,
                     int p, const std::array<bool, kMaxModelParameters>& fixed) {
  out.parameters.clear();
  for (int i = 0; i < p; ++i) {
    ParameterEstimate pe;
    pe.name = parameter_name(i);
    pe.unit = parameter_unit(i);
    pe.value = e.theta[static_cast<std::size_t>(i)];
    pe.fixed = fixed[static_cast<std::size_t>(i)];
    if (cov.report.available) {
      pe.standard_error = std::sqrt(std::max(0.0, cov.covariance(i, i)));
      pe.standard_error_white = std::sqrt(std::max(0.0, cov.covariance_white(i, i)));
    } else {
      pe.standard_error = pe.standard_error_white = std::numeric_limits<double>::quiet_NaN();
    }
    pe.standard_error_sandwich = pe.standard_error;
    set_interval(pe, cov.report.quantile, interval_scale(i, pe.value));
    out.parameters.push_back(pe);
  }
}

/// Scales and start values of phi for a physical start: positive parameters start at
/// phi = 0 with scale = their value (at least `floor` x 1e-3, so that the logarithm exists);
/// the bias at phi = d / scale with scale max(|d|, 1).
void parameterise(const std::array<double, kMaxModelParameters>& theta, int p,
                  std::array<double, kMaxModelParameters>& scale,
                  std::array<double, kMaxModelParameters>& phi) {
  for (int i = 0; i < p; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (is_positive_parameter(i)) {
      scale[u] = std::max(theta[u], 1e-3);
      phi[u] = 0.0;
    } else {
      scale[u] = std::max(std::abs(theta[u]), 1.0);
      phi[u] = theta[u] / scale[u];
    }
  }
}

/// d theta / d phi at phi (diagonal), for the covariance.
std::array<double, kMaxModelParameters> theta_derivative(
    const std::array<double, kMaxModelParameters>& theta,
    const std::array<double, kMaxModelParameters>& scale) {
  std::array<double, kMaxModelParameters> d{};
  for (int i = 0; i < kMaxModelParameters; ++i) {
    const auto u = static_cast<std::size_t>(i);
    d[u] = is_positive_parameter(i) ? theta[u] : scale[u];
  }
  return d;
}

/// A positive parameter that fell by four orders of magnitude from its start is zero for any
/// practical purpose, and its log has no curvature left: hold it there (for the covariance)
/// and say so, rather than lose the covariance of the others.
/// Returns the collapsed parameters: at the lower end of their range, they fail the fit.
std::vector<int> hold_collapsed(const double* phi, int p, const std::string& axis,
                                std::array<bool, kMaxModelParameters>& fixed,
                                std::vector<std::string>& notes) {
  constexpr double kCollapsedLog = -9.21;  // log(1e-4)
  std::vector<int> collapsed;
  for (int i = 0; i < p; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (is_positive_parameter(i) && !fixed[u] && phi[i] < kCollapsedLog) {
      fixed[u] = true;
      collapsed.push_back(i);
      notes.push_back(fmt::format(
          "axis {}: {} fell to {:.3g} of its start, negligible: held there (no interval)", axis,
          parameter_name(i), std::exp(phi[i])));
    }
  }
  return collapsed;
}

/// Every reason the fit of one axis is not accepted (FitProblem), after its covariance.
void collect_problems(AxisIdentification& out, const std::vector<int>& collapsed,
                      const SandwichResult& cov) {
  std::vector<FitProblem>& problems = out.problems;
  add_solver_problem(out.solver, problems);
  for (const int i : collapsed) {
    // A Stribeck term at 0 is the answer "this machine has none" (it is not in the plant block),
    // not a failure; m, c and L are.
    if (i == kStribeckIndex) continue;
    problems.push_back(
        {"at_bound",
         {parameter_name(i)},
         fmt::format("{} fell by four orders of magnitude from its start to {:.3g}: the logs want "
                     "it at 0 or below, where the model has no room for it",
                     parameter_name(i), out.parameter(i).value)});
  }
  for (FitProblem problem : cov.information.problems) {
    const auto& names = problem.parameters;
    if (std::find(names.begin(), names.end(), "coulomb_n") != names.end() &&
        std::find(names.begin(), names.end(), "bias_n") != names.end()) {
      problem.message +=
          " (Coulomb friction and the bias are the same constant force on an axis that moves "
          "only one way: log a motion that reverses)";
    }
    problems.push_back(std::move(problem));
  }
  add_estimate_problems(out.parameters, out.covariance, problems);
  for (FitProblem& problem : problems)
    problem.message = "axis " + out.axis + ": " + problem.message;
}

ResidualTransform make_transform(const IdentificationOptions& o) {
  return robust_transform(o.loss, o.loss_threshold);
}

/// The sandwich's input shared by both estimators: theta's p columns of `columns`, d theta /
/// d phi, the held parameters, confidence and threads.
SandwichInput sandwich_input(int p, int columns, const std::vector<ResidualBlock>& blocks,
                             const ResidualSet& residuals,
                             const std::array<double, kMaxModelParameters>& theta_per_phi,
                             const std::array<bool, kMaxModelParameters>& fixed,
                             const IdentificationOptions& o) {
  SandwichInput si;
  si.p = p;
  si.columns = columns;
  si.blocks = blocks;
  si.residuals = &residuals;
  si.theta_per_phi.assign(theta_per_phi.begin(), theta_per_phi.begin() + p);
  si.held.assign(fixed.begin(), fixed.begin() + p);
  si.confidence = o.confidence;
  si.threads = o.threads;
  si.name = parameter_name;
  return si;
}

/// The residual sets' log lengths.
std::vector<int> log_samples(const std::vector<LogAxis>& logs) {
  std::vector<int> samples;
  for (const LogAxis& la : logs) samples.push_back(la.samples());
  return samples;
}

// ---------------------------------------------------------------------------------------
// (a) Equation error.

template <int P>
AxisEstimate equation_error(const std::vector<LogAxis>& logs, const IdentificationOptions& o,
                            AxisIdentification& out, std::vector<std::string>& notes) {
  const auto start = Clock::now();
  const AxisModelOptions& model = o.model;
  out.residual_unit = std::string(1, 'N');  // not = "N": a GCC 12 -Wrestrict false positive

  // Used samples, contiguous per log.
  struct Used {
    std::vector<int> sample;
    std::vector<double> v, a, tau;
  };
  std::vector<Used> used(logs.size());
  int total = 0, stribeck_samples = 0;
  for (std::size_t l = 0; l < logs.size(); ++l) {
    const LogAxis& la = logs[l];
    for (int k = 0; k < la.samples(); ++k) {
      const auto uk = static_cast<std::size_t>(k);
      if (!la.used[uk]) continue;
      used[l].sample.push_back(k);
      used[l].v.push_back(la.velocity[uk]);
      used[l].a.push_back(la.acceleration[uk]);
      used[l].tau.push_back(la.force[uk]);
      if (model.stribeck && std::abs(la.velocity[uk]) < 2.0 * model.stribeck_velocity_m_per_s)
        ++stribeck_samples;
      ++total;
    }
  }
  if (total < 10 * P) {
    throw std::invalid_argument(
        fmt::format("axis {}: only {} samples are usable for the equation error (the axis barely "
                    "moves faster than "
                    "{} m/s away from the ends): the log does not excite the axis (log a faster "
                    "motion, or lower "
                    "--min-speed)",
                    out.axis, total, o.min_speed_m_per_s));
  }
  std::array<bool, kMaxModelParameters> fixed{};
  if (P > kStribeckIndex && stribeck_samples < std::max(10, total / 100)) {
    fixed[kStribeckIndex] = true;
    notes.push_back(
        fmt::format("axis {}: equation error holds the Stribeck term at 0 ({} used samples slower "
                    "than 2 v_st; lower "
                    "--min-speed to let it see the Stribeck region); simulation error estimates it",
                    out.axis, stribeck_samples));
  }

  // Closed-form least squares for the start: regressors a, v, f(v), 1 [, Stribeck shape].
  Eigen::Matrix<double, P, P> normal = Eigen::Matrix<double, P, P>::Zero();
  Eigen::Matrix<double, P, 1> rhs = Eigen::Matrix<double, P, 1>::Zero();
  for (const Used& u : used) {
    for (std::size_t k = 0; k < u.v.size(); ++k) {
      Eigen::Matrix<double, P, 1> x;
      x(kMassIndex) = u.a[k];
      x(kViscousIndex) = u.v[k];
      x(kCoulombIndex) = friction_shape(model.friction, u.v[k]);
      x(kBiasIndex) = 1.0;
      if constexpr (P > kStribeckIndex) {
        std::array<double, kMaxModelParameters> unit{};
        unit[kStribeckIndex] = 1.0;
        x(kStribeckIndex) =
            fixed[kStribeckIndex] ? 0.0 : stribeck_force(model, unit.data(), u.v[k]);
      }
      normal += x * x.transpose();
      rhs += x * u.tau[k];
    }
  }
  if constexpr (P > kStribeckIndex) {
    if (fixed[kStribeckIndex]) normal(kStribeckIndex, kStribeckIndex) = 1.0;
  }
  const Eigen::Matrix<double, P, 1> least_squares = normal.ldlt().solve(rhs);
  std::array<double, kMaxModelParameters> start_theta{};
  for (int i = 0; i < P; ++i) {
    const double v = least_squares(i);
    start_theta[static_cast<std::size_t>(i)] = std::isfinite(v) ? v : 0.0;
    if (is_positive_parameter(i) && !(v > 0.0) && !fixed[static_cast<std::size_t>(i)]) {
      notes.push_back(fmt::format(
          "axis {}: the least-squares start of {} was {:.4g}; started from 1e-3 instead", out.axis,
          parameter_name(i), v));
    }
  }
  std::array<double, kMaxModelParameters> scale{}, phi{};
  parameterise(start_theta, P, scale, phi);
  if (fixed[kStribeckIndex]) scale[kStribeckIndex] = 0.0;

  ResidualTransform transform = make_transform(o);
  ResidualSet residuals;
  const auto raw_residuals = [&] {
    std::array<double, kMaxModelParameters> p{};
    physical<P>(phi.data(), scale.data(), p.data());
    residuals.reset(log_samples(logs), 1, 0);
    for (std::size_t l = 0; l < logs.size(); ++l) {
      for (std::size_t k = 0; k < used[l].v.size(); ++k) {
        const auto s = static_cast<std::size_t>(used[l].sample[k]);
        residuals.raw[l][0][s] =
            used[l].tau[k] - model_force(model, p.data(), used[l].v[k], used[l].a[k]);
        residuals.present[l][0][s] = 1;
      }
    }
  };
  const auto update_scale = [&] {
    raw_residuals();
    transform.scale = robust_scales(residuals, kForceNoiseFloor_n)[0];
  };
  update_scale();

  ceres::Problem problem;
  std::vector<ResidualBlock> blocks;
  constexpr int kChunk = 1000;
  for (std::size_t l = 0; l < used.size(); ++l) {
    const Used& u = used[l];
    const int n = static_cast<int>(u.v.size());
    for (int first = 0; first < n; first += kChunk) {
      const int len = std::min(kChunk, n - first);
      const auto f = static_cast<std::size_t>(first);
      auto* functor = new EquationErrorChunk<P>{
          &model, scale.data(), &transform, u.v.data() + f, u.a.data() + f, u.tau.data() + f, len};
      auto* cost =
          new ceres::AutoDiffCostFunction<EquationErrorChunk<P>, ceres::DYNAMIC, P>(functor, len);
      problem.AddResidualBlock(cost, nullptr, phi.data());
      ResidualBlock b;
      b.cost = cost;
      b.parameters = {phi.data()};
      b.column = {0};
      b.log = static_cast<int>(l);
      b.data_rows = len;
      b.sample = u.sample.data() + f;
      blocks.push_back(b);
    }
  }
  // A held Stribeck term has scale 0: its column is zero and Levenberg-Marquardt leaves it.

  solve_with_loss(
      problem, identification_solver_options(o.equation_error_iterations, o.threads, false), o.loss,
      update_scale, out.solver, "axis " + out.axis + ", equation error", o.progress);
  raw_residuals();
  const std::vector<int> collapsed = hold_collapsed(phi.data(), P, out.axis, fixed, notes);

  AxisEstimate estimate;
  physical<P>(phi.data(), scale.data(), estimate.theta.data());
  const std::array<double, kMaxModelParameters> derivative =
      theta_derivative(estimate.theta, scale);
  SandwichInput si = sandwich_input(P, P, blocks, residuals, derivative, fixed, o);
  si.free_parameters = P - static_cast<int>(std::count(fixed.begin(), fixed.end(), true));
  // The filtered residual's autocorrelation rings (negative lobes) over a few cutoff periods:
  // blocks must span them or the batch means overstate the variance.
  si.minimum_block = static_cast<int>(std::ceil(4.0 / (o.filter_cutoff_hz * logs[0].ts)));
  const SandwichResult cov = sandwich(si);
  out.covariance = cov.report;
  fill_parameters(out, estimate, cov, P, fixed);
  collect_problems(out, collapsed, cov);

  // Whiteness at the filter's bandwidth: the residual decimated to 2 fc.
  const int stride =
      std::max(1, static_cast<int>(std::floor(1.0 / (2.0 * o.filter_cutoff_hz * logs[0].ts))));
  out.whiteness = whiteness(residuals, o.whiteness_lags, stride)[0];
  out.residual_rms = rms_present(residuals, out.samples_used)[0];
  out.noise_scale = transform.scale;
  out.wall_time_s = seconds_since(start);
  return estimate;
}

// ---------------------------------------------------------------------------------------
// (b) Simulation error by multiple shooting.

template <int P>
AxisEstimate simulation_error(const std::vector<LogAxis>& logs, const AxisEstimate& start_estimate,
                              const IdentificationOptions& o, AxisIdentification& out,
                              std::vector<std::string>& notes) {
  const auto start = Clock::now();
  const AxisModelOptions& model = o.model;
  out.residual_unit = std::string(1, 'm');

  std::array<double, kMaxModelParameters> start_theta = start_estimate.theta;
  if (P > kStribeckIndex && !(start_theta[kStribeckIndex] > 0.0)) {
    start_theta[kStribeckIndex] =
        0.01 * std::max(start_theta[kCoulombIndex], 1.0);  // log needs > 0
  }
  std::array<double, kMaxModelParameters> scale{}, phi{};
  parameterise(start_theta, P, scale, phi);

  // Segments and their states, started from the position and the filtered velocity.
  std::vector<double> sample_times;
  for (const LogAxis& la : logs) sample_times.push_back(la.ts);
  ShootingLayout<2> layout =
      shooting_layout<2>(log_samples(logs), sample_times, o.segment_s, [&](std::size_t l, int k) {
        const LogAxis& la = logs[l];
        const auto uk = static_cast<std::size_t>(k);
        return std::array<double, 2>{la.record->position_m[uk], la.velocity[uk]};
      });
  out.segments = static_cast<int>(layout.segments.size());
  const auto segment_functor = [&](std::size_t j, const ResidualTransform* transform) {
    const auto& s = layout.segments[j];
    const LogAxis& la = logs[static_cast<std::size_t>(s.log)];
    const auto f = static_cast<std::size_t>(s.first);
    const double weight_q = o.continuity_weight / transform->scale;
    return SegmentSimulation<P>{&model,
                                scale.data(),
                                transform,
                                la.record->position_m.data() + f,
                                la.record->force_n.data() + f,
                                s.length,
                                la.ts,
                                layout.has_next(j),
                                weight_q,
                                weight_q * s.length * la.ts};
  };

  ResidualTransform transform = make_transform(o);
  const ResidualTransform identity;
  ResidualSet residuals;
  const auto raw_residuals = [&] {
    std::array<double, kMaxModelParameters> p{};
    physical<P>(phi.data(), scale.data(), p.data());
    residuals.reset(log_samples(logs), 1, 1);
    for (const auto& s : layout.segments) {
      const LogAxis& la = logs[static_cast<std::size_t>(s.log)];
      const auto f = static_cast<std::size_t>(s.first);
      double q, v;
      shoot(model, p.data(), identity, la.record->position_m.data() + f,
            la.record->force_n.data() + f, s.length, la.ts, layout.states[s.state].data(),
            residuals.raw[static_cast<std::size_t>(s.log)][0].data() + f, q, v, false);
    }
  };
  const auto update_scale = [&] {
    raw_residuals();
    transform.scale = robust_scales(residuals, kPositionNoiseFloor_m)[0];
  };

  update_scale();

  // States and parameters together, with continuity.
  ceres::Problem problem;
  std::vector<ResidualBlock> blocks;
  for (std::size_t j = 0; j < layout.segments.size(); ++j) {
    // The defects w (q_end - q_j+1), w t_v (v_end - v_j+1).
    const SegmentSimulation<P> segment = segment_functor(j, &transform);
    blocks.push_back(add_shooting_block<SegmentSimulation<P>, 2, P>(
        problem, layout, j, segment, segment.n, {segment.weight_q, segment.weight_v},
        phi.data()));
  }

  // With a loss, the continuity weights stay those of the first scale (they only need to be
  // large).
  solve_with_loss(
      problem, identification_solver_options(o.simulation_error_iterations, o.threads, true),
      o.loss, update_scale, out.solver, "axis " + out.axis + ", simulation error", o.progress);
  raw_residuals();
  out.noise_scale = transform.scale;
  std::array<bool, kMaxModelParameters> fixed{};
  const std::vector<int> collapsed = hold_collapsed(phi.data(), P, out.axis, fixed, notes);

  AxisEstimate estimate;
  physical<P>(phi.data(), scale.data(), estimate.theta.data());
  estimate.initial_state = layout.initial_states();
  const std::array<double, kMaxModelParameters> derivative =
      theta_derivative(estimate.theta, scale);
  SandwichInput si =
      sandwich_input(P, layout.columns(P), blocks, residuals, derivative, fixed, o);
  si.free_parameters =
      layout.fitted(P - static_cast<int>(std::count(fixed.begin(), fixed.end(), true)));
  const SandwichResult cov = sandwich(si);
  out.covariance = cov.report;
  fill_parameters(out, estimate, cov, P, fixed);
  collect_problems(out, collapsed, cov);

  out.whiteness = whiteness(residuals, o.whiteness_lags, 1)[0];
  out.residual_rms = rms_present(residuals, out.samples_used)[0];
  out.wall_time_s = seconds_since(start);
  return estimate;
}

// ---------------------------------------------------------------------------------------
// Fit of the free-running model.

/// Least-squares initial state over the first segment of a log, parameters fixed.
std::array<double, 2> fit_initial_state(const LogAxis& la,
                                        const std::array<double, kMaxModelParameters>& theta,
                                        const IdentificationOptions& o) {
  std::array<double, 2> state = {la.record->position_m[0], la.velocity[0]};
  const int length = std::min(la.samples(), segment_samples(o.segment_s, la.ts));
  ResidualTransform transform;
  transform.scale = 1e-6;
  ceres::Problem problem;
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<SegmentState, ceres::DYNAMIC, 2>(
          new SegmentState{&o.model, theta, &transform, la.record->position_m.data(),
                           la.record->force_n.data(), length, la.ts},
          length),
      nullptr, state.data());
  ceres::Solver::Options so = identification_solver_options(20, 1, false);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return state;
}

LogFit free_run_fit(const LogAxis& la, const AxisEstimate& e, const std::array<double, 2>* state,
                    bool held_out, const IdentificationOptions& o) {
  LogFit fit;
  fit.file = la.log->file;
  fit.held_out = held_out;
  fit.samples = la.samples();
  const std::array<double, 2> s = state ? *state : fit_initial_state(la, e.theta, o);
  std::vector<double> q =
      simulate_model(o.model, e.theta.data(), s[0], s[1], la.record->force_n, la.ts);
  fit.fit_percent = fit_percent(la.record->position_m, q);
  double ss = 0.0;
  for (std::size_t k = 0; k < q.size(); ++k)
    ss += (q[k] - la.record->position_m[k]) * (q[k] - la.record->position_m[k]);
  fit.rms_error_m = std::sqrt(ss / static_cast<double>(std::max<std::size_t>(1, q.size())));
  fit.simulated_position_m = std::move(q);
  return fit;
}

template <int P>
void identify_axis(const std::vector<LogAxis>& estimation, const std::vector<LogAxis>& validation,
                   const IdentificationOptions& o, IdentificationSummary& summary,
                   std::size_t axis) {
  AxisIdentification eq;
  eq.axis = estimation[0].record->axis;
  const AxisEstimate eq_estimate = equation_error<P>(estimation, o, eq, summary.notes);
  for (const LogAxis& la : estimation)
    eq.fits.push_back(free_run_fit(la, eq_estimate, nullptr, false, o));
  for (const LogAxis& la : validation)
    eq.fits.push_back(free_run_fit(la, eq_estimate, nullptr, true, o));
  note_equation_error_intervals(eq.covariance, eq.whiteness.white());
  summary.estimators[0].axes[axis] = eq;
  if (o.estimator == Estimator::kEquationError) return;

  AxisIdentification sim;
  sim.axis = eq.axis;
  const AxisEstimate sim_estimate =
      simulation_error<P>(estimation, eq_estimate, o, sim, summary.notes);
  for (std::size_t l = 0; l < estimation.size(); ++l) {
    sim.fits.push_back(
        free_run_fit(estimation[l], sim_estimate, &sim_estimate.initial_state[l], false, o));
  }
  for (const LogAxis& la : validation)
    sim.fits.push_back(free_run_fit(la, sim_estimate, nullptr, true, o));
  add_systematic_component(sim.parameters, sim.covariance, eq.parameters, sim.whiteness.white(),
                           [&](int i) { return interval_scale(i, sim.parameter(i).value); });
  summary.estimators[1].axes[axis] = sim;
}

}  // namespace

IdentificationSummary identify(const std::vector<MotionLog>& estimation,
                               const std::vector<MotionLog>& validation,
                               const IdentificationOptions& o) {
  if (const std::string err = validate(o); !err.empty()) throw std::invalid_argument(err);
  if (estimation.empty())
    throw std::invalid_argument("identification needs at least one estimation log");
  ensure_solver_logging();
  const MotionLog& first = estimation.front();
  const auto check = [&](const MotionLog& log) {
    bool same = log.axes.size() == first.axes.size();
    for (std::size_t i = 0; same && i < log.axes.size(); ++i)
      same = log.axes[i].axis == first.axes[i].axis;
    if (!same) {
      throw std::invalid_argument(
          fmt::format("{}: its axes differ from those of {}: every log must carry the same axes",
                      log.file, first.file));
    }
    if (log.samples() < 3 || !(log.sample_time_s > 0.0)) {
      throw std::invalid_argument(fmt::format("{}: too short to identify from", log.file));
    }
  };
  for (const MotionLog& log : estimation) check(log);
  for (const MotionLog& log : validation) check(log);

  IdentificationSummary summary;
  for (const auto& logs : {std::cref(estimation), std::cref(validation)}) {
    for (const MotionLog& log : logs.get()) {
      for (const std::string& note : log.notes) summary.notes.push_back(log.file + ": " + note);
    }
  }
  summary.estimators.push_back(EstimatorResult{Estimator::kEquationError, {}, 0.0});
  if (o.estimator == Estimator::kSimulationError) {
    summary.estimators.push_back(EstimatorResult{Estimator::kSimulationError, {}, 0.0});
  }
  for (EstimatorResult& e : summary.estimators) e.axes.resize(first.axes.size());
  for (std::size_t a = 0; a < first.axes.size(); ++a) {
    std::vector<LogAxis> est, val;
    for (const MotionLog& log : estimation) est.push_back(prepare(log, a, o));
    for (const MotionLog& log : validation) val.push_back(prepare(log, a, o));
    if (o.model.stribeck) {
      identify_axis<5>(est, val, o, summary, a);
    } else {
      identify_axis<4>(est, val, o, summary, a);
    }
  }
  for (EstimatorResult& e : summary.estimators) {
    for (const AxisIdentification& a : e.axes) e.wall_time_s += a.wall_time_s;
  }
  summary.selected = static_cast<int>(summary.estimators.size()) - 1;
  return summary;
}

}  // namespace feedtune
