#pragma once
// Contour error: the signed distance from an actual point to the nearest point of the
// reference path, found locally so the search cannot jump across a self-intersection.

#include "trajectory/trajectory.h"

namespace feedtune {

struct ContourErrorOptions {
  /// Half-width of the search window around the guess, in path time [s]. The nearest point
  /// is searched only inside [t_guess - window, t_guess + window] (clamped to the path).
  double window_s = 0.25;
  int max_iterations = 20;
  double tolerance_s = 1e-12;  ///< Newton stops when the step in t is below this [s]
};

/// Result of a local nearest-point search.
struct ContourPoint {
  /// Distance to the path [m], positive when the point lies to the left of the direction
  /// of travel (cross(tangent, p - r) > 0), negative to the right.
  double signed_distance = 0.0;
  double path_time = 0.0;  ///< t of the nearest path point [s]
};

/// Exact local contour error: Newton on the path time t minimising |p - r(t)|^2, started at
/// t_guess (normally the current reference time) and confined to the window; safeguarded by
/// a coarse scan of the window when Newton fails to decrease the distance.
ContourPoint contour_error(const Trajectory& path, const Eigen::Vector2d& p, double t_guess,
                           const ContourErrorOptions& options = {});

/// Tangential approximation: component of the tracking error (p - r) normal to the
/// reference velocity at the same instant [m], signed as above. An extra metric only.
double contour_error_tangential(const PathSample& reference, const Eigen::Vector2d& p);

/// Circular approximation: distance from p to the osculating circle of the reference at the
/// same instant [m], signed as above; falls back to the tangential one on straight pieces.
double contour_error_circular(const PathSample& reference, const Eigen::Vector2d& p);

}  // namespace feedtune
