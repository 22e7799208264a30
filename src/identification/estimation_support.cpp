#include "identification/estimation_support.h"

#include <fmt/format.h>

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
  report.termination = ceres::TerminationTypeToString(summary.termination_type);
  report.message = summary.message;
  report.converged = summary.termination_type == ceres::CONVERGENCE;
  report.usable = summary.IsSolutionUsable();
  report.iterations += static_cast<int>(summary.iterations.size()) - 1;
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
