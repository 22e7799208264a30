#pragma once
// System identification of the feed-drive axes from recorded logs (README, "System
// identification"). Per axis, the model of identification/axis_model.h
//
//     m q'' + c q' + L f(q') [+ S exp(-(q'/v_st)^2) f(q')] + d = tau
//
// is fitted to measured positions and applied forces by two Ceres estimators, on every
// estimation log jointly (one parameter set per axis shared by all logs):
//
// (a) Equation error. Positions (or a measured velocity) and forces go through the same
//     zero-phase low-pass (second-order Butterworth, forward and backward); velocity and
//     acceleration are central differences of the filtered position; the force of sample k
//     is (tau_{k-1} + tau_k) / 2, exact for a zero-order-hold force on a mass. The residual
//     is the force error tau - model_force(q', q''). Samples within two cutoff periods of a
//     log's ends, or of any stretch slower than min_speed (reversals, standstill, where the
//     filtered sgn-like friction differs from the friction of the filtered velocity), are
//     left out. Linear in the parameters: a closed-form least squares gives Ceres its start.
// (b) Simulation error by multiple shooting. Each log is cut into segments; each segment's
//     initial state (q, q') is a parameter; the model is integrated over the segment with the
//     recorded force held over each sample (RK4, the simulator's scheme), with autodiff
//     through the templated plant (ceres::Jet); the residual is measured minus simulated
//     position, plus continuity defects between consecutive segments (weighted penalties).
//     Started from (a).
//
// Parameters stay physical through a transform: Ceres fits phi with m, c, L, S = scale exp(phi)
// (positive by construction; d = scale phi is free), so no bounds are needed. Robust losses
// (Huber, Cauchy) are applied per sample inside the residual (Ceres' LossFunction would act
// on a whole segment): r -> sign(r) sqrt(rho(r^2)) on the residual divided by a robust noise
// scale (1.4826 x median |r|, re-estimated once after a first solve).
//
// Uncertainty: the covariance of the estimates is a sandwich built from Ceres' covariance
// C = (J'J)^-1 (computed on each residual block's square-root information R, R'R = J_b'J_b,
// which is the same J'J in a few rows per block) and each residual's influence
// psi_k = C J_k' r_k on the parameters, summed over
// consecutive blocks of samples longer than the residual's correlation length (batch means):
// Cov = sum_blocks (sum_k in block psi_k)(sum_k in block psi_k)'. With white residuals this is
// the usual sigma^2 (J'J)^-1; with correlated ones (filtered equation-error residuals, model
// error) it does not pretend the samples are independent. Intervals use the Student-t quantile
// with (blocks - 1) degrees of freedom, on log m, log c, log L, log S (so intervals stay
// positive) and on d. What it assumes: the model structure is right and the
// residual is stationary with correlations shorter than a block; the covariance is the
// linearisation at the estimate. The white-noise standard errors are reported alongside.
// Continuity defects carry no noise: they shape C but add nothing to the sandwich. A
// positive parameter that falls four orders of magnitude below its start (no curvature left
// in its logarithm) is held there, flagged `fixed`, and named in the notes.
//
// Fit: the identified model simulated free-running from a fitted initial state (first
// segment) with the recorded force over each whole log, fit_percent of the positions.

#include "identification/axis_model.h"
#include "identification/motion_log.h"
#include "identification/statistics.h"

#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace feedtune {

enum class Estimator { kEquationError, kSimulationError };
const char* to_string(Estimator estimator);

enum class RobustLoss { kNone, kHuber, kCauchy };
const char* to_string(RobustLoss loss);

/// Why the solver stopped (Ceres' termination types; to_string gives Ceres' names).
enum class SolverTermination { kNotRun, kConvergence, kNoConvergence, kFailure, kUserSuccess, kUserFailure };
const char* to_string(SolverTermination termination);

/// Receives one line of progress (per solver iteration); the CLI prints it to stderr.
using ProgressFunction = std::function<void(const std::string&)>;

/// The options of the estimation pipeline, one struct for both models (the feed drive's
/// IdentificationOptions and the gantry's GantryIdentificationOptions add their model's own).
struct EstimationOptions {
  /// The estimator whose estimates become the plant block. Equation error always runs (it
  /// is the starting point); simulation error runs unless this is kEquationError.
  Estimator estimator = Estimator::kSimulationError;
  RobustLoss loss = RobustLoss::kNone;
  /// Threshold of the robust loss in robust noise scales; 0 takes 1.345 (Huber) or 2.3849
  /// (Cauchy), the 95%-efficiency constants.
  double loss_threshold = 0.0;
  // Equation error.
  double filter_cutoff_hz = 50.0;   ///< zero-phase low-pass of the derivatives [Hz]
  double min_speed_m_per_s = 2e-3;  ///< stretches slower than this are left out [m/s]
  int equation_error_iterations = 20;
  // Simulation error.
  double segment_s = 0.05;           ///< multiple-shooting segment length [s]
  double continuity_weight = 100.0;  ///< defect penalty relative to one noise scale
  /// The feed drive's quantised encoder logs need up to about 40 Levenberg-Marquardt
  /// iterations; the gantry keeps 30 (GantryIdentificationOptions).
  int simulation_error_iterations = 100;
  // Uncertainty and fit.
  double confidence = 0.95;
  int whiteness_lags = 20;
  int threads = 1;            ///< Ceres' and the covariance's threads
  ProgressFunction progress;  ///< empty: silent (may be called from several threads at once)
};

struct IdentificationOptions : EstimationOptions {
  AxisModelOptions model;
  bool use_velocity = false;  ///< derive q', q'' from the logged velocity, if any
};

/// Empty when the options are usable, else the first problem.
std::string validate(const IdentificationOptions& options);

struct ParameterEstimate {
  std::string name;  ///< "mass_kg", "viscous_n_s_per_m", "coulomb_n", "bias_n", "stribeck_n"
  std::string unit;
  double value = 0.0;
  /// What the interval uses: the sandwich's, combined with the systematic component when there
  /// is one (sqrt(sandwich^2 + systematic^2)).
  double standard_error = 0.0;
  double standard_error_sandwich = 0.0;  ///< the batch-means sandwich's alone
  double standard_error_white = 0.0;     ///< sigma^2 (J'J)^-1, assuming white residuals
  /// Model error that is not noise (README "Uncertainty"): the disagreement with the equation
  /// error, |theta - theta_equation|, when the residual is not white; else 0.
  double systematic_error = 0.0;
  double lower = 0.0, upper = 0.0;  ///< confidence interval
  bool fixed = false;               ///< held constant by this estimator (not identifiable)
};

/// Why a fit is not accepted (README, "Failed fits"): the results say it, and the command offers
/// no plant block for it unless told to.
struct FitProblem {
  /// "no_convergence" (Ceres stopped before its tolerances were met), "at_bound" (a parameter
  /// ended at the lower end of its range), "rank_deficient" (parameters the logs do not tell
  /// apart), "no_intervals" (no covariance), "not_finite" (an estimate is NaN or infinite).
  std::string reason;
  std::vector<std::string> parameters;  ///< the parameters concerned (may be empty)
  std::string message;                  ///< one sentence for people
};

struct CovarianceReport {
  bool available = false;
  std::string message;  ///< why not, when not available
  /// Smallest eigenvalue of the information J'J about the parameters (the segment states
  /// profiled out, held parameters left out), scaled to a unit diagonal: 1 when every parameter
  /// is determined independently of the others, 0 when a combination is not determined at all
  /// (NaN: not computed). Below kIdentifiabilityTolerance the fit is rank deficient.
  double identifiability = std::numeric_limits<double>::quiet_NaN();
  int block_length = 0;  ///< samples per block of the sandwich
  int blocks = 0;
  double correlation_length =
      0.0;                ///< lag where the residual autocorrelation drops below 0.1 [samples]
  double quantile = 0.0;  ///< Student-t quantile used for the intervals
  std::vector<std::vector<double>> correlation;  ///< parameter correlation matrix (sandwich)
  /// The intervals carry a systematic component (ParameterEstimate::systematic_error).
  bool systematic_component = false;
  /// What the residual test means for the intervals, in one sentence (empty: nothing to say).
  std::string interval_note;
};

struct SolverReport {
  std::string brief_report;  ///< ceres::Solver::Summary::BriefReport() of the last solve
  SolverTermination termination = SolverTermination::kNotRun;
  std::string message;
  bool converged() const { return termination == SolverTermination::kConvergence; }
  bool usable = false;
  int iterations = 0;  ///< over every solve (robust losses solve twice)
  double initial_cost = 0.0, final_cost = 0.0;
};

/// Fit of the free-running model on one log.
struct LogFit {
  std::string file;
  bool held_out = false;  ///< a validation log (or held-out tail), not used to estimate
  int samples = 0;
  double fit_percent = 0.0;  ///< NaN when the simulation did not stay finite
  double rms_error_m = 0.0;
  /// The free-running model's position at every sample of the log [m] (the first is the
  /// fitted initial position): the `yhat` of fit_percent; measured minus this is the residual.
  std::vector<double> simulated_position_m;
};

struct AxisIdentification {
  std::string axis;
  std::vector<ParameterEstimate> parameters;  ///< in ModelParameter order
  CovarianceReport covariance;
  SolverReport solver;
  WhitenessTest whiteness;
  int samples_used = 0;       ///< residual samples (after the equation error's exclusions)
  int segments = 0;           ///< multiple-shooting segments (simulation error)
  double residual_rms = 0.0;  ///< of the raw residual, in residual_unit
  double noise_scale = 0.0;   ///< robust scale the residual was divided by
  std::string residual_unit;  ///< "N" (equation error) or "m" (simulation error)
  std::vector<LogFit> fits;
  double wall_time_s = 0.0;
  std::vector<FitProblem> problems;  ///< empty: the fit is accepted
  bool failed() const { return !problems.empty(); }
  const ParameterEstimate& parameter(int index) const {
    return parameters[static_cast<std::size_t>(index)];
  }
};

struct EstimatorResult {
  Estimator estimator = Estimator::kEquationError;
  std::vector<AxisIdentification> axes;
  double wall_time_s = 0.0;
  bool failed() const {
    for (const AxisIdentification& a : axes) {
      if (a.failed()) return true;
    }
    return false;
  }
};

struct IdentificationSummary {
  std::vector<EstimatorResult> estimators;  ///< equation error first, then simulation error
  int selected = 0;                         ///< index of the estimator of the plant block
  std::vector<std::string> notes;
  const EstimatorResult& result() const { return estimators[static_cast<std::size_t>(selected)]; }
  /// The plant block's estimator failed on some axis (AxisIdentification::problems).
  bool failed() const { return result().failed(); }
};

/// Identifies every axis of the logs. Every log (estimation and validation) must carry the
/// same axes in the same order. Throws std::invalid_argument when the options are invalid or
/// the logs do not match; a fit that does not converge, ends at a bound, is rank deficient or
/// has no covariance is a result (AxisIdentification::problems), not an exception.
IdentificationSummary identify(const std::vector<MotionLog>& estimation,
                               const std::vector<MotionLog>& validation,
                               const IdentificationOptions& options);

/// Splits a log at `fraction` of its samples from the end: {head, tail}. Used to hold out the
/// tail of each estimation log for validation.
std::pair<MotionLog, MotionLog> split_log(const MotionLog& log, double tail_fraction);

/// Free-running simulation of the model from (q0, v0) with the recorded force: positions at
/// every sample [m] (the first is q0).
std::vector<double> simulate_model(const AxisModelOptions& model, const double* theta, double q0,
                                   double v0, const std::vector<double>& force,
                                   double sample_time_s);

}  // namespace feedtune
