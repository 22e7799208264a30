// The one sandwich covariance (src/identification/sandwich.h) on problems with known answers: a
// straight-line regression y = a + b x + e, whose white-noise covariance is s^2 (X'X)^-1 exactly
// and whose batch-means intervals must cover (a, b) at their stated rate when e is an AR(1)
// process, where the white-noise intervals are far too narrow.

#include <gtest/gtest.h>

#include <ceres/ceres.h>
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "identification/residual_set.h"
#include "identification/sandwich.h"

namespace feedtune {
namespace {

/// Residuals (y_k - a - b x_k) / sigma of `n` samples from `first`.
struct LineChunk {
  const std::vector<double>* x;
  const std::vector<double>* y;
  int first, n;
  double sigma;
  template <typename T>
  bool operator()(const T* theta, T* residual) const {
    for (int k = 0; k < n; ++k) {
      const auto s = static_cast<std::size_t>(first + k);
      residual[k] = (T((*y)[s]) - theta[0] - theta[1] * (*x)[s]) / sigma;
    }
    return true;
  }
};

struct LineFit {
  Eigen::Vector2d theta;
  SandwichResult result;
};

/// Least squares of the line through (x, y) and its sandwich, in blocks of `chunk` samples;
/// `held` (2 entries) holds parameters.
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y, int chunk,
                 std::vector<char> held = {0, 0}) {
  const int n = static_cast<int>(x.size());
  Eigen::MatrixXd design(n, 2);
  Eigen::VectorXd target(n);
  for (int k = 0; k < n; ++k) {
    design(k, 0) = 1.0;
    design(k, 1) = x[static_cast<std::size_t>(k)];
    target(k) = y[static_cast<std::size_t>(k)];
  }
  LineFit fit;
  fit.theta = design.colPivHouseholderQr().solve(target);
  std::vector<double> storage = {fit.theta[0], fit.theta[1]};
  const double sigma = 0.5;  // any scale: the covariance is in theta's units

  ResidualSet residuals;
  residuals.reset({n}, 1, 1);
  for (int k = 0; k < n; ++k) {
    const auto s = static_cast<std::size_t>(k);
    residuals.raw[0][0][s] = y[s] - fit.theta[0] - fit.theta[1] * x[s];
  }
  SandwichInput in;
  in.p = 2;
  in.columns = 2;
  in.residuals = &residuals;
  in.theta_per_phi = {1.0, 1.0};
  in.held = std::move(held);
  in.free_parameters = 2;
  in.name = [](int i) { return std::string(i == 0 ? "a" : "b"); };
  std::vector<std::unique_ptr<ceres::CostFunction>> owned;
  for (int first = 0; first < n; first += chunk) {
    const int len = std::min(chunk, n - first);
    owned.emplace_back(new ceres::AutoDiffCostFunction<LineChunk, ceres::DYNAMIC, 2>(
        new LineChunk{&x, &y, first, len, sigma}, len));
    ResidualBlock b;
    b.cost = owned.back().get();
    b.parameters = {storage.data()};
    b.column = {0};
    b.data_rows = len;
    b.first_sample = first;
    in.blocks.push_back(b);
  }
  fit.result = sandwich(in);
  return fit;
}

std::vector<double> ramp(int n) {
  std::vector<double> x(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) x[static_cast<std::size_t>(k)] = 2.0 * k / (n - 1) - 1.0;
  return x;
}

/// AR(1) noise of innovation scale `innovation` and coefficient `rho`, started stationary.
std::vector<double> ar1(int n, double rho, double innovation, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, innovation);
  std::vector<double> e(static_cast<std::size_t>(n));
  double state = normal(rng) / std::sqrt(1.0 - rho * rho);
  for (auto& v : e) {
    state = rho * state + normal(rng);
    v = state;
  }
  return e;
}

TEST(Sandwich, WhiteNoiseCovarianceIsTheLeastSquaresOne) {
  constexpr int kSamples = 5000;
  std::mt19937_64 rng(7);
  const std::vector<double> x = ramp(kSamples);
  const std::vector<double> e = ar1(kSamples, 0.0, 0.01, rng);
  std::vector<double> y(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) y[k] = 1.5 + 0.3 * x[k] + e[k];
  const LineFit fit = fit_line(x, y, 700);
  ASSERT_TRUE(fit.result.report.available) << fit.result.report.message;

  Eigen::MatrixXd design(kSamples, 2);
  double rss = 0.0;
  for (int k = 0; k < kSamples; ++k) {
    const auto s = static_cast<std::size_t>(k);
    design(k, 0) = 1.0;
    design(k, 1) = x[s];
    const double r = y[s] - fit.theta[0] - fit.theta[1] * x[s];
    rss += r * r;
  }
  const Eigen::Matrix2d expected =
      (design.transpose() * design).inverse() * (rss / (kSamples - 2));
  // Round-off of two different factorisations of a 2 x 2 normal matrix.
  constexpr double kRoundOff = 1e-9;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      EXPECT_NEAR(fit.result.covariance_white(i, j), expected(i, j),
                  kRoundOff * std::abs(expected(i, i)));
    }
  }
  // On white noise the correlation length is one sample, the blocks two samples long, and the
  // batch means estimate the same covariance: within five standard errors of a variance from
  // 2500 blocks (relative standard error sqrt(2 / 2500) = 0.028).
  EXPECT_EQ(fit.result.report.blocks, 2500);
  for (int i = 0; i < 2; ++i) {
    const double ratio = fit.result.covariance(i, i) / expected(i, i);
    EXPECT_GT(ratio, 1.0 - 5 * 0.028) << i;
    EXPECT_LT(ratio, 1.0 + 5 * 0.028) << i;
  }
}

TEST(Sandwich, BatchMeansIntervalsCoverUnderCorrelatedNoise) {
  // AR(1) with rho = 0.9: the OLS variance is about (1 + rho) / (1 - rho) = 19 times the
  // white-noise formula's, so white intervals would cover about 35%.
  constexpr int kSamples = 8000;
  constexpr int kLogs = 120;
  constexpr double kRho = 0.9;
  const std::vector<double> x = ramp(kSamples);
  std::mt19937_64 rng(11);
  int covered_a = 0, covered_b = 0, white_covered_a = 0;
  double inflation = 0.0;
  for (int log = 0; log < kLogs; ++log) {
    const std::vector<double> e = ar1(kSamples, kRho, 0.01, rng);
    std::vector<double> y(x.size());
    for (std::size_t k = 0; k < x.size(); ++k) y[k] = 1.5 + 0.3 * x[k] + e[k];
    const LineFit fit = fit_line(x, y, 1000);
    ASSERT_TRUE(fit.result.report.available) << fit.result.report.message;
    const double t = fit.result.report.quantile;
    const double se_a = std::sqrt(fit.result.covariance(0, 0));
    const double se_b = std::sqrt(fit.result.covariance(1, 1));
    covered_a += std::abs(fit.theta[0] - 1.5) <= t * se_a ? 1 : 0;
    covered_b += std::abs(fit.theta[1] - 0.3) <= t * se_b ? 1 : 0;
    white_covered_a +=
        std::abs(fit.theta[0] - 1.5) <= t * std::sqrt(fit.result.covariance_white(0, 0)) ? 1 : 0;
    inflation += fit.result.covariance(0, 0) / fit.result.covariance_white(0, 0) / kLogs;
  }
  std::printf("batch means: a covered by %d of %d, b by %d; white intervals cover a %d times; "
              "mean variance ratio %.1f\n",
              covered_a, kLogs, covered_b, white_covered_a, inflation);
  // 95% intervals over 120 logs: a binomial count of mean 114 and standard deviation 2.4. Batch
  // means of finite blocks understate a long-run variance somewhat (measured here: ratio 15.4
  // against 19, coverage 109 and 107 of 120), so the bound is 104 (87%); the white intervals
  // (45 of 120) stay far below it.
  EXPECT_GE(covered_a, 104) << "of " << kLogs;
  EXPECT_GE(covered_b, 104) << "of " << kLogs;
  EXPECT_LT(white_covered_a, 80) << "of " << kLogs;
  // The mean variance ratio is near the AR(1) long-run factor (1 + rho) / (1 - rho) = 19.
  EXPECT_GT(inflation, 12.0);
  EXPECT_LT(inflation, 26.0);
}

TEST(Sandwich, AHeldParameterIsConditionedOnAndHasNoVariance) {
  constexpr int kSamples = 3000;
  std::mt19937_64 rng(3);
  // x not centred, so the intercept's variance depends on whether the slope is known.
  std::vector<double> x = ramp(kSamples);
  for (double& v : x) v += 1.0;
  const std::vector<double> e = ar1(kSamples, 0.0, 0.01, rng);
  std::vector<double> y(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) y[k] = 1.5 + 0.3 * x[k] + e[k];
  const LineFit both = fit_line(x, y, 500);
  const LineFit held = fit_line(x, y, 500, {0, 1});
  ASSERT_TRUE(held.result.report.available) << held.result.report.message;
  EXPECT_EQ(held.result.covariance(1, 1), 0.0);
  EXPECT_EQ(held.result.covariance_white(0, 1), 0.0);
  // The conditional white variance of the intercept is s^2 / n (its regressor is 1).
  double rss = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double r = y[k] - both.theta[0] - both.theta[1] * x[k];
    rss += r * r;
  }
  EXPECT_NEAR(held.result.covariance_white(0, 0) * kSamples * (kSamples - 2) / rss, 1.0, 1e-9);
  EXPECT_LT(held.result.covariance_white(0, 0), 0.5 * both.result.covariance_white(0, 0));
}

TEST(Sandwich, AConstantRegressorTwiceIsRankDeficient) {
  constexpr int kSamples = 2000;
  // x constant: its column equals the intercept's times 0.7.
  const std::vector<double> x(kSamples, 0.7);
  std::mt19937_64 rng(5);
  const std::vector<double> e = ar1(kSamples, 0.0, 0.01, rng);
  std::vector<double> y(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) y[k] = 1.5 + e[k];
  const LineFit fit = fit_line(x, y, 500);
  EXPECT_FALSE(fit.result.report.available);
  EXPECT_NE(fit.result.report.message.find("rank deficient"), std::string::npos)
      << fit.result.report.message;
  ASSERT_FALSE(fit.result.information.problems.empty());
  EXPECT_EQ(fit.result.information.problems.front().reason, "rank_deficient");
}

}  // namespace
}  // namespace feedtune
