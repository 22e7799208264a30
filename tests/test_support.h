#pragma once
// Shared helpers for the tests: small scenario builders.

#include "controller/registry.h"
#include "disturbance/disturbance.h"
#include "plant/feed_drive.h"
#include "sim/simulator.h"
#include "trajectory/builtin.h"

#include <Eigen/Core>

#include <map>
#include <string>
#include <vector>

namespace feedtune::testing {

inline ControllerPtr controller(const std::string& type, const FeedDrive& nominal, double ts,
                                const std::map<std::string, double>& gains = {}) {
  GainVector g(controller_gain_specs(type));
  for (const auto& [name, value] : gains) g.set(name, value);
  return make_controller(type, g, nominal, ts);
}

inline TrajectoryPtr butterfly() { return make_butterfly(ButterflyOptions{}); }

/// Times at which the butterfly passes through P = (0, -A (e - 2)), the pole of its polar form
/// x + i (y + A (e - 2)) = A r(u) e^{i (pi/2 - u)}: every zero of r(u) = e^{cos u} - 2 cos 4u
/// maps to P, so P is a point where several branches of the path cross. Found as the minima of
/// |r(t) - P| on a fine grid, refined by bisection on d/dt |r(t) - P|^2 = 2 (r - P) . v.
inline std::vector<double> pole_passes(const Trajectory& path, const Eigen::Vector2d& pole) {
  const auto slope = [&](double t) {
    const PathSample s = path.evaluate(t);
    return (s.position - pole).dot(s.velocity);
  };
  const auto distance = [&](double t) { return (path.evaluate(t).position - pole).norm(); };
  std::vector<double> passes;
  constexpr int kGrid = 20000;
  const double step = path.duration() / kGrid;
  for (int i = 1; i < kGrid; ++i) {
    const double t = step * i;
    if (!(slope(t - step) < 0.0 && slope(t + step) > 0.0)) continue;
    if (distance(t) > distance(t - step) || distance(t) > distance(t + step)) continue;
    double left = t - step;
    double right = t + step;
    for (int k = 0; k < 100; ++k) {
      const double mid = 0.5 * (left + right);
      (slope(mid) < 0.0 ? left : right) = mid;
    }
    const double pass = 0.5 * (left + right);
    if (distance(pass) < 1e-12) passes.push_back(pass);
  }
  return passes;
}

/// Unit normal to the left of the direction of travel. Where the path is at rest, the
/// direction of travel is that of the first non-zero derivative (acceleration, then jerk).
inline Eigen::Vector2d left_normal(const PathSample& s) {
  Eigen::Vector2d direction = s.velocity;
  if (direction.squaredNorm() == 0.0) direction = s.acceleration;
  if (direction.squaredNorm() == 0.0) direction = s.jerk;
  direction.normalize();
  return Eigen::Vector2d(-direction.y(), direction.x());
}

}  // namespace feedtune::testing
