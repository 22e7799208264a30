#include "identification/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace feedtune {

double fit_percent(const std::vector<double>& y, const std::vector<double>& yhat) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (y.size() != yhat.size() || y.empty()) return nan;
  double mean = 0.0;
  for (const double v : y) mean += v;
  mean /= static_cast<double>(y.size());
  double error = 0.0, spread = 0.0;
  for (std::size_t k = 0; k < y.size(); ++k) {
    if (!std::isfinite(yhat[k])) return nan;
    error += (y[k] - yhat[k]) * (y[k] - yhat[k]);
    spread += (y[k] - mean) * (y[k] - mean);
  }
  if (!(spread > 0.0)) return nan;
  return 100.0 * (1.0 - std::sqrt(error / spread));
}

double autocorrelation(const std::vector<double>& r, const std::vector<char>& present, int lag) {
  const std::size_t n = r.size();
  const auto l = static_cast<std::size_t>(lag);
  double mean = 0.0;
  std::size_t count = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (present[k]) {
      mean += r[k];
      ++count;
    }
  }
  if (count < 2) return 0.0;
  mean /= static_cast<double>(count);
  double c0 = 0.0, cl = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!present[k]) continue;
    c0 += (r[k] - mean) * (r[k] - mean);
    if (k + l < n && present[k + l]) cl += (r[k] - mean) * (r[k + l] - mean);
  }
  return c0 > 0.0 ? cl / c0 : 0.0;
}

WhitenessTest ljung_box(const std::vector<double>& r, const std::vector<char>& present, int lags,
                        int stride) {
  WhitenessTest t;
  t.lags = lags;
  t.stride = std::max(stride, 1);
  std::size_t count = 0;
  for (const char p : present) count += p ? 1 : 0;
  t.samples = static_cast<int>(count / static_cast<std::size_t>(t.stride));
  const double n = t.samples;
  double q = 0.0;
  for (int l = 1; l <= lags; ++l) {
    const double rho = autocorrelation(r, present, l * t.stride);
    t.autocorrelation.push_back(rho);
    if (n - l > 0) q += rho * rho / (n - l);
  }
  t.q_statistic = n * (n + 2.0) * q;
  t.p_value = chi_square_upper_tail(t.q_statistic, lags);
  return t;
}

namespace {

// Regularised lower incomplete gamma P(a, x) (series) and upper Q(a, x) (continued fraction),
// as in Numerical Recipes 6.2.
double gamma_series(double a, double x) {
  double sum = 1.0 / a, term = sum, ap = a;
  for (int i = 0; i < 1000; ++i) {
    ap += 1.0;
    term *= x / ap;
    sum += term;
    if (std::abs(term) < std::abs(sum) * 1e-15) break;
  }
  return sum * std::exp(-x + a * std::log(x) - std::lgamma(a));
}

double gamma_continued_fraction(double a, double x) {
  constexpr double kTiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / kTiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < 1e-15) break;
  }
  return std::exp(-x + a * std::log(x) - std::lgamma(a)) * h;
}

// Regularised incomplete beta I_x(a, b) by its continued fraction (Numerical Recipes 6.4).
double beta_continued_fraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  const double qab = a + b, qap = a + 1.0, qam = a - 1.0;
  double c = 1.0, d = 1.0 - qab * x / qap;
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m < 1000; ++m) {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1.0 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1.0 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < 1e-15) break;
  }
  return h;
}

double incomplete_beta(double a, double b, double x) {
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                                a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1.0) / (a + b + 2.0)) return front * beta_continued_fraction(a, b, x) / a;
  return 1.0 - front * beta_continued_fraction(b, a, 1.0 - x) / b;
}

}  // namespace

double chi_square_upper_tail(double x, double k) {
  if (!(x > 0.0)) return 1.0;
  const double a = 0.5 * k, z = 0.5 * x;
  if (z < a + 1.0) return 1.0 - gamma_series(a, z);
  return gamma_continued_fraction(a, z);
}

double student_t_quantile(double confidence, double dof) {
  // P(|T| > t) = I_{dof / (dof + t^2)}(dof / 2, 1 / 2), decreasing in t: bisect.
  const double tail = 1.0 - confidence;
  double lo = 0.0, hi = 1.0;
  const auto two_sided_tail = [&](double t) {
    return incomplete_beta(0.5 * dof, 0.5, dof / (dof + t * t));
  };
  while (two_sided_tail(hi) > tail && hi < 1e6) hi *= 2.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (two_sided_tail(mid) > tail)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

double robust_sigma(const std::vector<double>& r, const std::vector<char>& present) {
  std::vector<double> a;
  a.reserve(r.size());
  for (std::size_t k = 0; k < r.size(); ++k) {
    if (present[k]) a.push_back(std::abs(r[k]));
  }
  if (a.empty()) return 0.0;
  const auto mid = a.begin() + static_cast<std::ptrdiff_t>(a.size() / 2);
  std::nth_element(a.begin(), mid, a.end());
  return 1.4826 * *mid;
}

}  // namespace feedtune
