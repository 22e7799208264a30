#pragma once
// Pieces of the Ceres estimators that both identifications here use (the feed drive's,
// identify.cpp, and the gantry's, gantry_identify.cpp): the residual weighting with its robust
// loss, the solver options and their report, multiple-shooting segments and the residual block
// that ties consecutive segments together.

#include "identification/identify.h"

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace feedtune {

/// Residual weighting: r = raw / scale, then the robust transform r -> sign(r) sqrt(rho(r^2)),
/// so that the plain sum of squares Ceres minimises is sum rho(r_k^2) sample by sample. Doing it
/// inside the residual rather than with a Ceres LossFunction keeps the covariance's Jacobian
/// and residuals those of the robustified problem (Ceres' covariance ignores loss functions).
struct ResidualTransform {
  RobustLoss loss = RobustLoss::kNone;
  double threshold = 1.345;  ///< in units of scale
  double scale = 1.0;        ///< noise scale of the raw residual

  template <typename T>
  T operator()(const T& raw) const {
    using std::abs;
    using std::log1p;
    using std::sqrt;
    const T r = raw / scale;
    const double d = threshold;
    if (loss == RobustLoss::kHuber) {
      const T a = abs(r);
      if (!(a > T(d))) return r;
      const T magnitude = sqrt(2.0 * d * a - d * d);
      return r < T(0.0) ? T(-magnitude) : magnitude;
    }
    if (loss == RobustLoss::kCauchy) {
      const T s = r * r;
      if (s < T(1e-12 * d * d)) return T(r * (1.0 - s / (4.0 * d * d)));
      return T(r * sqrt(d * d * log1p(s / (d * d)) / s));
    }
    return r;
  }
};

/// Smallest noise scale a residual is divided by, per residual unit: a log with no noise at all
/// (an exact simulator log) must not divide by zero. The equation error's residual is a force
/// [N], the simulation error's a position [m] (a millionth of the finest encoder count).
inline constexpr double kForceNoiseFloor_n = 1e-9;
inline constexpr double kPositionNoiseFloor_m = 1e-12;

/// The transform of `loss` with `threshold` noise scales (0: 1.345 for Huber, 2.3849 for Cauchy,
/// 95% efficiency on Gaussian noise), scale 1.
ResidualTransform robust_transform(RobustLoss loss, double threshold);

/// Levenberg-Marquardt with `iterations` at most; sparse normal Cholesky (multiple shooting) or
/// dense QR. Residuals are meant in noise scales, so the cost is about half the residual count at
/// the optimum and a relative change of 1e-7 moves the estimates by a small fraction of one
/// standard error: that is where it stops. Parameter bounds are enforced by projecting the step
/// (no projected line search, which would cost Jacobians).
ceres::Solver::Options identification_solver_options(int iterations, int threads, bool sparse);

/// Records a solve: the brief report, termination and costs of this solve; iterations add up
/// over solves, and the initial cost is the first solve's (`first`).
void record_solve(const ceres::Solver::Summary& summary, SolverReport& report, bool first);

/// Solves `problem` and records it in `report`. With a robust loss, `rescale` then re-estimates
/// the noise scales from the robust fit's residuals and the problem is solved again from there:
/// the first scales come from a least-squares start, inflated by what the loss discounts.
/// `progress` (when set) gets one line per iteration, headed by `label`.
void solve_with_loss(ceres::Problem& problem, ceres::Solver::Options options, RobustLoss loss,
                     const std::function<void()>& rescale, SolverReport& report,
                     const std::string& label = {}, const ProgressFunction& progress = {});

// ---------------------------------------------------------------------------------------
// The batch-means sandwich (README, "Uncertainty"): each residual's influence on theta summed
// over blocks of samples longer than the residuals' correlation length.

/// Block length of the batch means [samples]: twice the correlation length, at most a twentieth
/// of the data, never below `minimum`.
int batch_block_length(double correlation_length, int total_samples, int minimum);

/// Sum over blocks of s s', s the influence summed over one block, and the number of blocks.
struct BatchMeans {
  Eigen::MatrixXd meat;
  int blocks = 0;
};

/// Batch means of the influences `psi` (per log, at least p rows x samples; the first p rows
/// are used): each log cut into consecutive blocks of `block` samples, a block counting when one
/// of its samples holds data (`has_data` per log and sample).
BatchMeans batch_means(const std::vector<Eigen::MatrixXd>& psi,
                       const std::vector<std::vector<char>>& has_data, int block, int p);

/// Marks `report` available with a covariance from `blocks` blocks: the Student-t quantile of
/// `confidence` with blocks - 1 degrees of freedom and the correlation matrix.
void set_covariance(CovarianceReport& report, const Eigen::MatrixXd& covariance, int blocks,
                    double confidence);

/// How an interval is formed from an estimate and its standard error.
enum class IntervalScale {
  kLog,       ///< of log theta: theta exp(+-t se / theta) (positive parameters)
  kLinear,    ///< theta +- t se
  kFromZero,  ///< [0, theta + t se] (a positive parameter held at its lower bound)
};

/// Sets p.lower and p.upper from p.value and p.standard_error with Student-t quantile `t`.
void set_interval(ParameterEstimate& p, double t, IntervalScale scale);

/// The simulation error's intervals on residuals that are not white (README "Uncertainty").
/// Its sandwich then describes noise that is not all there is: output-error fitting of a closed
/// loop is biased when the encoder's error feeds back through the controller into the force,
/// and so is a friction law that is not exactly the model's. Neither shows in the spread of the
/// residual's influence, so the sandwich intervals miss the truth (measured: 9-22% coverage on
/// quantised encoder logs). The equation error, whose filtered regression sees those errors
/// differently, keeps calibrated intervals on the same logs; the disagreement of the two
/// estimates is taken as a systematic component, se = sqrt(se_sandwich^2 + (theta_sim -
/// theta_eq)^2). When `residual_white` the sandwich stands and only the note is set. `equation`
/// is empty or lacks a parameter when the equation error has no usable estimate: then the note
/// says the intervals may be too narrow. `scale(i)` gives each parameter's interval form.
void add_systematic_component(std::vector<ParameterEstimate>& simulation,
                              CovarianceReport& covariance,
                              const std::vector<ParameterEstimate>& equation, bool residual_white,
                              const std::function<IntervalScale(int)>& scale);

/// The equation error's note on its intervals: they are always the sandwich's, whose blocks
/// span its filtered residual's correlation; on residuals that are not white the note says so
/// and that they were measured calibrated on quantised encoder logs (README "Uncertainty").
void note_equation_error_intervals(CovarianceReport& covariance, bool residual_white);

// ---------------------------------------------------------------------------------------
// When a fit is not accepted (README, "Failed fits").

/// An eigenvalue of the correlation-scaled information (CovarianceReport::identifiability) below
/// this is a combination of parameters the logs do not determine: for two parameters, a
/// correlation of their estimates beyond 1 - 1e-8 in magnitude, the combination known 10^4 times
/// less well than each parameter alone would be. Measured (README, "Failed fits"): 1.4e-3 to
/// 4.7e-2 on the feed drive's shipped logs, 6e-5 for the gantry (2.7e-8 with its masses
/// estimated, the weakest fit that still passes); 6.7e-10 and below for an axis that never
/// reverses (Coulomb friction against the bias).
inline constexpr double kIdentifiabilityTolerance = 1e-8;

/// Components of a near-null direction (unit length) at least this large name its parameters.
inline constexpr double kDirectionComponent = 0.3;

/// The information about theta and what it says about identifiability.
struct InformationCheck {
  double identifiability = std::numeric_limits<double>::quiet_NaN();
  std::vector<FitProblem> problems;  ///< "rank_deficient", one per undetermined direction
};

/// Checks the normal matrix J'J over theta (columns [0, p)) and nuisance parameters (the segment
/// states, columns [p, n)): the states are profiled out (Schur complement), `held` parameters
/// (p entries, true: pinned) left out, the rest scaled to a unit diagonal; each eigenvalue below
/// kIdentifiabilityTolerance names the parameters of its eigenvector (`name` of an index).
InformationCheck check_information(const Eigen::SparseMatrix<double>& normal, int p,
                                   const std::vector<char>& held,
                                   const std::function<std::string(int)>& name);

/// Adds a "no_convergence" problem unless the solve converged.
void add_solver_problem(const SolverReport& report, std::vector<FitProblem>& problems);

/// Adds "no_intervals" (no covariance, with its reason) and "not_finite" (estimates that are not
/// finite) problems.
void add_estimate_problems(const std::vector<ParameterEstimate>& parameters,
                           const CovarianceReport& covariance, std::vector<FitProblem>& problems);

/// Empty when the options both models share (loss threshold, filter, minimum speed, segment,
/// continuity weight, iteration limits, confidence, whiteness lags, threads) are usable, else the
/// first problem; each model's validate() adds its own checks.
inline std::string validate_estimation(const EstimationOptions& o) {
  if (!(o.loss_threshold >= 0.0))
    return fmt::format("loss threshold {} must be >= 0", o.loss_threshold);
  if (!(o.filter_cutoff_hz > 0.0))
    return fmt::format("filter cutoff {} Hz must be > 0", o.filter_cutoff_hz);
  if (!(o.min_speed_m_per_s >= 0.0))
    return fmt::format("minimum speed {} m/s must be >= 0", o.min_speed_m_per_s);
  if (!(o.segment_s > 0.0)) return fmt::format("segment length {} s must be > 0", o.segment_s);
  if (!(o.continuity_weight > 0.0))
    return fmt::format("continuity weight {} must be > 0", o.continuity_weight);
  if (o.equation_error_iterations < 1 || o.simulation_error_iterations < 1)
    return "iteration limits must be >= 1";
  if (!(o.confidence > 0.0 && o.confidence < 1.0))
    return fmt::format("confidence {} must be in (0, 1)", o.confidence);
  if (o.whiteness_lags < 1) return fmt::format("whiteness lags {} must be >= 1", o.whiteness_lags);
  if (o.threads < 1) return fmt::format("threads {} must be >= 1", o.threads);
  return {};
}

// ---------------------------------------------------------------------------------------
// Log preparation.

/// Samples the zero-phase filter of `cutoff_hz` smears a stop or an end over at `sample_time_s`:
/// two cutoff periods.
std::size_t filter_guard(double cutoff_hz, double sample_time_s);

/// The equation error's samples: 1 farther than `guard` samples from every `slow` sample and
/// from both ends of the log (where the filtered velocity and acceleration are not to be
/// trusted).
std::vector<char> away_from_slow(const std::vector<char>& slow, std::size_t guard);

// ---------------------------------------------------------------------------------------
// Multiple shooting.

/// Samples per multiple-shooting segment of `segment_s` seconds at `sample_time_s` (at least 10).
int segment_samples(double segment_s, double sample_time_s);

/// Starts of the segments of a log of `samples` samples, `length` each; a last segment shorter
/// than half the length joins the one before.
std::vector<int> segment_starts(int samples, int length);

/// Multiple-shooting residual block over (s_j, s_j+1, theta). `Segment` is an autodiff functor
/// of (s_j, theta) writing `data_residuals` residuals and then the weighted end state
/// w * state(end of segment j) (kState values); this block subtracts w * s_j+1 from those, the
/// continuity defects. Autodiff covers (s_j, theta) only: the defects are linear in s_j+1, whose
/// Jacobian (-w on the diagonal) is written here, so the Jets carry kState + kParameters
/// derivatives rather than 2 kState + kParameters.
template <class Segment, int kState, int kParameters>
class ShootingCost final : public ceres::CostFunction {
 public:
  /// Takes ownership of `segment`.
  ShootingCost(Segment* segment, int data_residuals,
               const std::array<double, static_cast<std::size_t>(kState)>& weight)
      : inner_(segment, data_residuals + kState), data_(data_residuals), weight_(weight) {
    set_num_residuals(data_ + kState);
    *mutable_parameter_block_sizes() = {kState, kState, kParameters};
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* inner_parameters[2] = {parameters[0], parameters[2]};
    double* inner_jacobians[2] = {jacobians ? jacobians[0] : nullptr,
                                  jacobians ? jacobians[2] : nullptr};
    if (!inner_.Evaluate(inner_parameters, residuals, jacobians ? inner_jacobians : nullptr))
      return false;
    for (int i = 0; i < kState; ++i)
      residuals[data_ + i] -= weight_[static_cast<std::size_t>(i)] * parameters[1][i];
    if (jacobians && jacobians[1]) {
      std::fill(jacobians[1], jacobians[1] + kState * (data_ + kState), 0.0);
      for (int i = 0; i < kState; ++i)
        jacobians[1][kState * (data_ + i) + i] = -weight_[static_cast<std::size_t>(i)];
    }
    return true;
  }

 private:
  ceres::AutoDiffCostFunction<Segment, ceres::DYNAMIC, kState, kParameters> inner_;
  int data_;
  std::array<double, static_cast<std::size_t>(kState)> weight_;
};

}  // namespace feedtune
