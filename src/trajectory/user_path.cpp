#include "trajectory/user_path.h"

#include "core/input_error.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <utility>

namespace feedtune {

namespace {

using Eigen::Vector2d;

// Interpolation: one cubic spline per axis through (t_k, x_k) and (t_k, y_k), with
// "not-a-knot" end conditions (the third derivative is continuous at the second and the
// second-to-last knot, so the first two and last two intervals are each one cubic).
//
// Why not-a-knot rather than natural: a natural spline forces zero acceleration at both
// ends, which is wrong for almost every sampled path (a sampled circle has centripetal
// acceleration everywhere), and the error it injects near the ends is O(h^2) in position
// and O(1) in acceleration. Not-a-knot assumes nothing about the ends, keeps the O(h^4)
// accuracy of the interior up to the ends and reproduces any cubic polynomial exactly.
// It needs at least 4 points, which is the minimum the loader accepts anyway.
// Clamped (given end slopes) would need data the CSV does not have; periodic would only
// suit closed paths.
//
// The spline is computed in the slope form (as de Boor and MATLAB's spline do): the knot
// slopes s_k solve a tridiagonal system. Thomas' algorithm solves it without pivoting: the
// interior rows are diagonally dominant and, for any positive spacings, eliminating the
// not-a-knot end rows leaves every pivot positive.

/// Piecewise-cubic coefficients of one axis on one interval, in the local time w = t - t_k:
///   q(w) = c0 + c1 w + c2 w^2 + c3 w^3.
struct CubicPiece {
  double c0 = 0.0;
  double c1 = 0.0;
  double c2 = 0.0;
  double c3 = 0.0;
};

/// Slopes at the knots of the not-a-knot cubic spline through (t_k, y_k); n >= 4.
std::vector<double> not_a_knot_slopes(const std::vector<double>& t, const std::vector<double>& y) {
  const std::size_t n = t.size();
  std::vector<double> h(n - 1), secant(n - 1);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    h[k] = t[k + 1] - t[k];
    secant[k] = (y[k + 1] - y[k]) / h[k];
  }

  // Row k: sub[k] s_{k-1} + diag[k] s_k + super[k] s_{k+1} = rhs[k].
  std::vector<double> sub(n, 0.0), diag(n, 0.0), super(n, 0.0), rhs(n, 0.0);
  const double span_first = t[2] - t[0];
  diag[0] = h[1];
  super[0] = span_first;
  rhs[0] = ((h[0] + 2.0 * span_first) * h[1] * secant[0] + h[0] * h[0] * secant[1]) / span_first;
  for (std::size_t k = 1; k + 1 < n; ++k) {
    sub[k] = h[k];
    diag[k] = 2.0 * (h[k - 1] + h[k]);
    super[k] = h[k - 1];
    rhs[k] = 3.0 * (h[k] * secant[k - 1] + h[k - 1] * secant[k]);
  }
  const double span_last = t[n - 1] - t[n - 3];
  sub[n - 1] = span_last;
  diag[n - 1] = h[n - 3];
  rhs[n - 1] = (h[n - 2] * h[n - 2] * secant[n - 3] +
                (2.0 * span_last + h[n - 2]) * h[n - 3] * secant[n - 2]) /
               span_last;

  // Thomas' algorithm: forward elimination, then back substitution.
  for (std::size_t k = 1; k < n; ++k) {
    const double factor = sub[k] / diag[k - 1];
    diag[k] -= factor * super[k - 1];
    rhs[k] -= factor * rhs[k - 1];
  }
  std::vector<double> slope(n);
  slope[n - 1] = rhs[n - 1] / diag[n - 1];
  for (std::size_t k = n - 1; k-- > 0;) {
    slope[k] = (rhs[k] - super[k] * slope[k + 1]) / diag[k];
  }
  return slope;
}

/// Cubic Hermite pieces from the knot values and slopes.
std::vector<CubicPiece> cubic_pieces(const std::vector<double>& t, const std::vector<double>& y) {
  const std::vector<double> slope = not_a_knot_slopes(t, y);
  std::vector<CubicPiece> pieces(t.size() - 1);
  for (std::size_t k = 0; k + 1 < t.size(); ++k) {
    const double h = t[k + 1] - t[k];
    const double secant = (y[k + 1] - y[k]) / h;
    pieces[k].c0 = y[k];
    pieces[k].c1 = slope[k];
    pieces[k].c2 = (3.0 * secant - 2.0 * slope[k] - slope[k + 1]) / h;
    pieces[k].c3 = (slope[k] + slope[k + 1] - 2.0 * secant) / (h * h);
  }
  return pieces;
}

class UserPath final : public Trajectory {
 public:
  /// knots start at 0 and increase strictly; at least 4 of them (checked by the factory).
  UserPath(std::vector<double> knots, const std::vector<double>& x, const std::vector<double>& y)
      : knots_(std::move(knots)), x_(cubic_pieces(knots_, x)), y_(cubic_pieces(knots_, y)) {}

  std::string_view name() const override { return "user_path"; }
  double duration() const override { return knots_.back(); }

  PathSample evaluate(double t) const override {
    const double clamped = std::clamp(t, 0.0, knots_.back());
    // Interval k holds [t_k, t_{k+1}); the end time belongs to the last interval.
    const auto after = std::upper_bound(knots_.begin() + 1, knots_.end() - 1, clamped);
    const auto k = static_cast<std::size_t>(after - knots_.begin()) - 1;
    const double w = clamped - knots_[k];

    PathSample sample;
    sample.position = Vector2d(value(x_[k], w), value(y_[k], w));
    sample.velocity = Vector2d(first(x_[k], w), first(y_[k], w));
    sample.acceleration = Vector2d(second(x_[k], w), second(y_[k], w));
    sample.jerk = Vector2d(6.0 * x_[k].c3, 6.0 * y_[k].c3);
    return sample;
  }

 private:
  static double value(const CubicPiece& c, double w) {
    return c.c0 + w * (c.c1 + w * (c.c2 + w * c.c3));
  }
  static double first(const CubicPiece& c, double w) {
    return c.c1 + w * (2.0 * c.c2 + w * 3.0 * c.c3);
  }
  static double second(const CubicPiece& c, double w) { return 2.0 * c.c2 + w * 6.0 * c.c3; }

  std::vector<double> knots_;
  std::vector<CubicPiece> x_;
  std::vector<CubicPiece> y_;
};

constexpr std::size_t kMinimumPoints = 4;

std::string format_number(double value) {
  std::array<char, 32> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

}  // namespace

TrajectoryPtr make_user_path(const std::vector<double>& t, const std::vector<Eigen::Vector2d>& p,
                             const std::string& source) {
  if (t.size() != p.size()) {
    throw std::invalid_argument("make_user_path: " + std::to_string(t.size()) + " times but " +
                                std::to_string(p.size()) + " points");
  }
  if (t.size() < kMinimumPoints) {
    throw InputError(source, "", std::to_string(t.size()) + " points",
                     "a user path needs at least 4 points (t, x, y)");
  }
  const auto point_field = [](std::size_t k, const char* column) {
    return "point " + std::to_string(k + 1) + ", " + column;
  };
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (!std::isfinite(t[k])) {
      throw InputError(source, point_field(k, "t"), format_number(t[k]), "must be finite");
    }
    if (!std::isfinite(p[k].x())) {
      throw InputError(source, point_field(k, "x"), format_number(p[k].x()), "must be finite");
    }
    if (!std::isfinite(p[k].y())) {
      throw InputError(source, point_field(k, "y"), format_number(p[k].y()), "must be finite");
    }
    if (k > 0 && !(t[k] > t[k - 1])) {
      throw InputError(
          source, point_field(k, "t"), format_number(t[k]),
          "times must increase strictly (previous point has t = " + format_number(t[k - 1]) + ")");
    }
  }

  std::vector<double> knots(t.size()), x(t.size()), y(t.size());
  for (std::size_t k = 0; k < t.size(); ++k) {
    knots[k] = t[k] - t[0];
    x[k] = p[k].x();
    y[k] = p[k].y();
  }
  return std::make_shared<const UserPath>(std::move(knots), x, y);
}

}  // namespace feedtune
