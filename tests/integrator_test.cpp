// RK4 convergence order on a linear mass-damper with a known solution.

#include "core/rk4.h"

#include <Eigen/Core>
#include <gtest/gtest.h>

#include <cmath>

namespace feedtune {
namespace {

// m x'' + c x' = F (constant force): v(t) = F/c + (v0 - F/c) e^{-c t/m},
// x(t) = x0 + (F/c) t + (m/c)(v0 - F/c)(1 - e^{-c t/m}).
struct MassDamper {
  double m = 2.0, c = 3.0, force = 5.0;
  Eigen::Vector2d exact(double t, const Eigen::Vector2d& x0) const {
    const double vinf = force / c;
    const double decay = std::exp(-c * t / m);
    return {x0[0] + vinf * t + (m / c) * (x0[1] - vinf) * (1.0 - decay), vinf + (x0[1] - vinf) * decay};
  }
};

double final_error(int steps) {
  const MassDamper md;
  const Eigen::Vector2d x0(0.1, -1.0);
  const double t_end = 2.0;
  const double h = t_end / steps;
  const auto f = [&](double, const Eigen::Vector2d& x) {
    return Eigen::Vector2d(x[1], (md.force - md.c * x[1]) / md.m);
  };
  Eigen::Vector2d x = x0;
  for (int k = 0; k < steps; ++k) x = rk4_step(f, k * h, x, h);
  return (x - md.exact(t_end, x0)).norm();
}

TEST(Integrator, Rk4IsFourthOrderOnMassDamper) {
  // Halving h divides the error by 2^p; in the asymptotic regime p must be 4 to within 0.1
  // (round-off stays far below the errors at these step counts).
  constexpr double kOrderTolerance = 0.1;
  double previous = final_error(40);
  for (int steps : {80, 160, 320}) {
    const double e = final_error(steps);
    const double order = std::log2(previous / e);
    EXPECT_NEAR(order, 4.0, kOrderTolerance) << steps << " steps";
    previous = e;
  }
  EXPECT_LT(final_error(320), 1e-10);
}

}  // namespace
}  // namespace feedtune
