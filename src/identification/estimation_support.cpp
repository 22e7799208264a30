#include "identification/estimation_support.h"

#include <fmt/format.h>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <cmath>
#include <utility>

#include "identification/statistics.h"

namespace feedtune {

ResidualTransform robust_transform(RobustLoss loss, double threshold) {
  ResidualTransform t;
  t.loss = loss;
  t.threshold = threshold > 0.0 ? threshold : (loss == RobustLoss::kCauchy ? 2.3849 : 1.345);
  return t;
}

ceres::Solver::Options identification_solver_options(int iterations, int threads, bool sparse) {
  ceres::Solver::Options s;
  s.minimizer_type = ceres::TRUST_REGION;
  s.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  s.linear_solver_type = sparse ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
  s.max_num_iterations = iterations;
  s.num_threads = threads;
  s.function_tolerance = 1e-7;
  s.parameter_tolerance = 1e-10;
  s.gradient_tolerance = 1e-14;
  s.max_num_line_search_step_size_iterations = 0;
  s.logging_type = ceres::SILENT;
  s.minimizer_progress_to_stdout = false;
  return s;
}

void record_solve(const ceres::Solver::Summary& summary, SolverReport& report, bool first) {
  report.brief_report = summary.BriefReport();
  switch (summary.termination_type) {
    case ceres::CONVERGENCE: report.termination = SolverTermination::kConvergence; break;
    case ceres::NO_CONVERGENCE: report.termination = SolverTermination::kNoConvergence; break;
    case ceres::USER_SUCCESS: report.termination = SolverTermination::kUserSuccess; break;
    case ceres::USER_FAILURE: report.termination = SolverTermination::kUserFailure; break;
    case ceres::FAILURE: report.termination = SolverTermination::kFailure; break;
  }
  report.message = summary.message;
  report.usable = summary.IsSolutionUsable();
  report.iterations += std::max(0, static_cast<int>(summary.iterations.size()) - 1);
  if (first) report.initial_cost = summary.initial_cost;
  report.final_cost = summary.final_cost;
}

namespace {

/// One progress line per Levenberg-Marquardt iteration.
class ProgressLines final : public ceres::IterationCallback {
 public:
  ProgressLines(std::string label, const ProgressFunction& progress)
      : label_(std::move(label)), progress_(progress) {}
  void set_pass(int pass) { pass_ = pass; }
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    progress_(fmt::format("{}{}: iteration {}, cost {:.7g}{}", label_,
                          pass_ > 1 ? " (noise scales re-estimated)" : "", s.iteration, s.cost,
                          s.step_is_successful || s.iteration == 0 ? "" : " (step rejected)"));
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::string label_;
  const ProgressFunction& progress_;
  int pass_ = 1;
};

}  // namespace

void solve_with_loss(ceres::Problem& problem, ceres::Solver::Options options, RobustLoss loss,
                     const std::function<void()>& rescale, SolverReport& report,
                     const std::string& label, const ProgressFunction& progress) {
  ProgressLines lines(label, progress);
  if (progress) options.callbacks.push_back(&lines);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  record_solve(summary, report, true);
  if (loss == RobustLoss::kNone) return;
  rescale();
  lines.set_pass(2);
  ceres::Solve(options, &problem, &summary);
  record_solve(summary, report, false);
}

int batch_block_length(double correlation_length, int total_samples, int minimum) {
  return std::max(minimum, std::min(static_cast<int>(std::ceil(2.0 * correlation_length)),
                                    std::max(1, total_samples / 20)));
}

BatchMeans batch_means(const std::vector<Eigen::MatrixXd>& psi,
                       const std::vector<std::vector<char>>& has_data, int block, int p) {
  BatchMeans out;
  out.meat = Eigen::MatrixXd::Zero(p, p);
  for (std::size_t l = 0; l < psi.size(); ++l) {
    const auto n = static_cast<int>(psi[l].cols());
    const std::vector<char>& data = has_data[l];
    for (int start = 0; start < n; start += block) {
      const int len = std::min(block, n - start);
      if (std::none_of(data.begin() + start, data.begin() + start + len,
                       [](char v) { return v != 0; }))
        continue;
      const Eigen::VectorXd s = psi[l].middleCols(start, len).topRows(p).rowwise().sum();
      out.meat += s * s.transpose();
      ++out.blocks;
    }
  }
  return out;
}

void set_covariance(CovarianceReport& report, const Eigen::MatrixXd& covariance, int blocks,
                    double confidence) {
  const auto p = static_cast<std::size_t>(covariance.rows());
  report.available = true;
  report.quantile = student_t_quantile(confidence, blocks - 1);
  report.correlation.assign(p, std::vector<double>(p, 0.0));
  for (Eigen::Index i = 0; i < covariance.rows(); ++i) {
    for (Eigen::Index j = 0; j < covariance.cols(); ++j) {
      const double denom = std::sqrt(covariance(i, i) * covariance(j, j));
      report.correlation[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] =
          denom > 0.0 ? covariance(i, j) / denom : (i == j ? 1.0 : 0.0);
    }
  }
}

void set_interval(ParameterEstimate& p, double t, IntervalScale scale) {
  switch (scale) {
    case IntervalScale::kLog: {
      const double factor = std::exp(t * p.standard_error / p.value);
      p.lower = p.value / factor;
      p.upper = p.value * factor;
      return;
    }
    case IntervalScale::kLinear:
      p.lower = p.value - t * p.standard_error;
      p.upper = p.value + t * p.standard_error;
      return;
    case IntervalScale::kFromZero:
      p.lower = 0.0;
      p.upper = p.value + t * p.standard_error;
      return;
  }
}

void add_systematic_component(std::vector<ParameterEstimate>& simulation,
                              CovarianceReport& covariance,
                              const std::vector<ParameterEstimate>& equation, bool residual_white,
                              const std::function<IntervalScale(int)>& scale) {
  if (!covariance.available) return;
  if (residual_white) {
    covariance.interval_note =
        "the residual is white: the intervals are the sandwich's and assume the model is right";
    return;
  }
  bool compared = !equation.empty();
  for (std::size_t i = 0; compared && i < simulation.size(); ++i)
    compared = i < equation.size() && std::isfinite(equation[i].value);
  if (!compared) {
    covariance.interval_note =
        "the residual is not white and there is no equation-error estimate to compare with: the "
        "intervals are the sandwich's and may be too narrow";
    return;
  }
  for (std::size_t i = 0; i < simulation.size(); ++i) {
    ParameterEstimate& p = simulation[i];
    p.systematic_error = std::abs(p.value - equation[i].value);
    p.standard_error = std::hypot(p.standard_error_sandwich, p.systematic_error);
    set_interval(p, covariance.quantile, scale(static_cast<int>(i)));
  }
  covariance.systematic_component = true;
  covariance.interval_note =
      "the residual is not white (model error or quantisation, not only noise): each interval "
      "adds the disagreement with the equation error as a systematic component";
}

void note_equation_error_intervals(CovarianceReport& covariance, bool residual_white) {
  if (!covariance.available) return;
  covariance.interval_note =
      residual_white
          ? "the residual is white: the intervals are the sandwich's"
          : "the residual is not white (filtered quantisation or model error): the intervals are "
            "the sandwich's over blocks longer than its correlation, measured calibrated on "
            "quantised encoder logs (README, Uncertainty)";
}

InformationCheck check_information(const Eigen::SparseMatrix<double>& normal, int p,
                                   const std::vector<char>& held,
                                   const std::function<std::string(int)>& name) {
  InformationCheck out;
  for (Eigen::Index k = 0; k < normal.outerSize(); ++k) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(normal, k); it; ++it) {
      if (!std::isfinite(it.value())) {
        out.problems.push_back(
            {"not_finite",
             {},
             "the residuals or their derivatives are not finite at the estimate"});
        return out;
      }
    }
  }
  const auto n = static_cast<int>(normal.rows());
  const int ns = n - p;
  Eigen::MatrixXd information = normal.topLeftCorner(p, p).toDense();
  if (ns > 0) {
    // Profile the states out: S = H_tt - H_ts H_ss^-1 H_st, with H_ss Jacobi-scaled (positions
    // and velocities differ by orders of magnitude).
    const Eigen::SparseMatrix<double> states = normal.bottomRightCorner(ns, ns);
    Eigen::VectorXd d = states.diagonal();
    for (Eigen::Index i = 0; i < d.size(); ++i) d[i] = d[i] > 0.0 ? 1.0 / std::sqrt(d[i]) : 1.0;
    const Eigen::SparseMatrix<double> scaled = d.asDiagonal() * states * d.asDiagonal();
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(scaled);
    if (ldlt.info() != Eigen::Success) {
      out.identifiability = 0.0;
      out.problems.push_back(
          {"rank_deficient", {}, "the segments' initial states are not determined by the logs"});
      return out;
    }
    const Eigen::MatrixXd cross = d.asDiagonal() * normal.bottomLeftCorner(ns, p).toDense();
    information -= cross.transpose() * ldlt.solve(cross);
  }
  std::vector<int> free;
  for (int i = 0; i < p; ++i) {
    if (!held[static_cast<std::size_t>(i)]) free.push_back(i);
  }
  const auto m = static_cast<Eigen::Index>(free.size());
  const auto at = [&](Eigen::Index i) { return free[static_cast<std::size_t>(i)]; };
  if (m == 0) return out;
  Eigen::MatrixXd scaled(m, m);
  Eigen::VectorXd diagonal(m);
  for (Eigen::Index i = 0; i < m; ++i) diagonal[i] = information(at(i), at(i));
  // A parameter whose column is zero, or that the states explain entirely, is not determined.
  for (Eigen::Index i = 0; i < m; ++i) {
    const double raw = normal.coeff(at(i), at(i));
    if (!(diagonal[i] > kIdentifiabilityTolerance * raw) || !(raw > 0.0)) {
      out.identifiability = 0.0;
      out.problems.push_back({"rank_deficient",
                              {name(at(i))},
                              fmt::format("{} is not determined by the logs (it does not change "
                                          "the residuals independently of the other unknowns)",
                                          name(at(i)))});
    }
  }
  if (!out.problems.empty()) return out;
  for (Eigen::Index i = 0; i < m; ++i) {
    for (Eigen::Index j = 0; j < m; ++j)
      scaled(i, j) = information(at(i), at(j)) / std::sqrt(diagonal[i] * diagonal[j]);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(scaled);
  if (eigen.info() != Eigen::Success) return out;
  out.identifiability = std::max(0.0, eigen.eigenvalues()[0]);
  for (Eigen::Index k = 0; k < m && eigen.eigenvalues()[k] < kIdentifiabilityTolerance; ++k) {
    const Eigen::VectorXd u = eigen.eigenvectors().col(k);
    std::vector<Eigen::Index> order;
    for (Eigen::Index i = 0; i < m; ++i) {
      if (std::abs(u[i]) >= kDirectionComponent) order.push_back(i);
    }
    std::sort(order.begin(), order.end(),
              [&](Eigen::Index a, Eigen::Index b) { return std::abs(u[a]) > std::abs(u[b]); });
    FitProblem problem{"rank_deficient", {}, {}};
    std::string combination;
    for (const Eigen::Index i : order) {
      const std::string pname = name(at(i));
      problem.parameters.push_back(pname);
      combination += fmt::format("{}{:+.3f} {}", combination.empty() ? "" : " ", u[i], pname);
    }
    std::string names;
    for (std::size_t i = 0; i < problem.parameters.size(); ++i) {
      names += (i == 0 ? "" : (i + 1 == problem.parameters.size() ? " and " : ", ")) +
               problem.parameters[i];
    }
    problem.message = fmt::format(
        "{} cannot be told apart from these logs: the combination {} (each in units of its own "
        "standard error) carries {:.2g} of the information a parameter alone would, below {:g}; "
        "their estimates and intervals mean nothing",
        names, combination, std::max(0.0, eigen.eigenvalues()[k]), kIdentifiabilityTolerance);
    out.problems.push_back(std::move(problem));
  }
  return out;
}

void add_solver_problem(const SolverReport& report, std::vector<FitProblem>& problems) {
  if (report.converged()) return;
  problems.push_back({"no_convergence",
                      {},
                      fmt::format("Ceres stopped with {} after {} iterations ({}): the estimates "
                                  "are not an optimum{}",
                                  to_string(report.termination), report.iterations, report.message,
                                  report.termination == SolverTermination::kNoConvergence
                                      ? " (raise --max-iterations, or see the other reasons)"
                                      : "")});
}

void add_estimate_problems(const std::vector<ParameterEstimate>& parameters,
                           const CovarianceReport& covariance, std::vector<FitProblem>& problems) {
  FitProblem not_finite{"not_finite", {}, {}};
  for (const ParameterEstimate& p : parameters) {
    if (!std::isfinite(p.value)) not_finite.parameters.push_back(p.name);
  }
  if (!not_finite.parameters.empty()) {
    not_finite.message = "estimates that are not finite: " + not_finite.parameters.front() +
                         (not_finite.parameters.size() > 1 ? " and others" : "");
    problems.push_back(not_finite);
  }
  if (!covariance.available) {
    problems.push_back({"no_intervals", {}, "no intervals: " + covariance.message});
  }
}

std::size_t filter_guard(double cutoff_hz, double sample_time_s) {
  return static_cast<std::size_t>(std::ceil(2.0 / (cutoff_hz * sample_time_s)));
}

std::vector<char> away_from_slow(const std::vector<char>& slow, std::size_t guard) {
  const std::size_t n = slow.size();
  std::vector<char> used(n, 1);
  constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
  std::size_t last = kNone;
  for (std::size_t k = 0; k < n; ++k) {
    if (slow[k]) last = k;
    if (last != kNone && k - last <= guard) used[k] = 0;
  }
  last = kNone;
  for (std::size_t k = n; k-- > 0;) {
    if (slow[k]) last = k;
    if (last != kNone && last - k <= guard) used[k] = 0;
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (k <= guard || k + guard >= n) used[k] = 0;
  }
  return used;
}

int segment_samples(double segment_s, double sample_time_s) {
  return std::max(10, static_cast<int>(std::lround(segment_s / sample_time_s)));
}

std::vector<int> segment_starts(int samples, int length) {
  std::vector<int> starts;
  for (int s = 0; s < samples; s += length) starts.push_back(s);
  if (starts.size() > 1 && samples - starts.back() < length / 2) starts.pop_back();
  return starts;
}

}  // namespace feedtune
