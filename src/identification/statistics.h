#pragma once
// Statistics for identification: fit percentage, residual whiteness, distribution quantiles,
// the robust noise scale; and the zero-phase filter used for derivatives (core/).

#include <vector>

#include "core/zero_phase_filter.h"

namespace feedtune {

/// Fit percentage (normalised root-mean-square error): 100 (1 - ||y - yhat|| / ||y - mean(y)||).
/// 100 is a perfect fit, 0 no better than the mean, negative worse. NaN when y is constant or
/// yhat has a non-finite entry.
double fit_percent(const std::vector<double>& y, const std::vector<double>& yhat);

/// Ljung-Box portmanteau test of residual whiteness on lags stride, 2 stride, ..., lags stride
/// (stride > 1 tests the residual decimated by `stride`, for residuals that were low-pass
/// filtered on purpose). Q = n (n + 2) sum_l rho_l^2 / (n - l) over the decimated length n,
/// compared with chi-square(lags): p < 0.05 says the residual is not white.
struct WhitenessTest {
  int lags = 0;
  int stride = 1;
  int samples = 0;  ///< decimated length n
  double q_statistic = 0.0;
  double p_value = 0.0;
  std::vector<double> autocorrelation;  ///< rho at the tested lags
  bool white() const { return p_value >= 0.05; }
};

/// `residual` holds the residuals in time order; `present[k]` false marks samples not used
/// (lag products that touch one are skipped).
WhitenessTest ljung_box(const std::vector<double>& residual, const std::vector<char>& present,
                        int lags, int stride);

/// Sample autocorrelation at one lag, over the pairs where both samples are present.
double autocorrelation(const std::vector<double>& residual, const std::vector<char>& present,
                       int lag);

/// Upper tail P(X > x) of the chi-square distribution with k degrees of freedom.
double chi_square_upper_tail(double x, double k);

/// Two-sided Student-t quantile: the t with P(|T| <= t) = confidence, `dof` > 0 degrees of
/// freedom (large dof tends to the normal quantile, 1.95996 for 0.95).
double student_t_quantile(double confidence, double dof);

/// Median of the absolute values times 1.4826: a robust estimate of the standard deviation
/// of a zero-mean Gaussian sample (ignores `present[k]` false).
double robust_sigma(const std::vector<double>& residual, const std::vector<char>& present);

}  // namespace feedtune
