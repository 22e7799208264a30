#pragma once
// Contour error: the signed distance from an actual point to the nearest point of the
// reference path, found locally so the search cannot jump across a self-intersection.

#include "trajectory/trajectory.h"

namespace feedtune {

struct ContourErrorOptions {
  /// Half-width of the search window around the guess, in path time [s]. The nearest point
  /// is searched only inside [t_guess - window, t_guess + window] (clamped to the path).
  /// It must be shorter than the time between two passes of the path through one point
  /// (0.52 s at least for the default butterfly, whose six branches cross at (0, -A (e - 2))),
  /// and longer than the lag of the actual point behind the reference.
  double window_s = 0.25;
  /// Newton iterations before falling back to the scan; 0 scans at once.
  int max_iterations = 20;
  /// Newton stops when the step in t is below this [s], or when the step would move the
  /// path point by less than the rounding noise of positions (~1e-15 m).
  double tolerance_s = 1e-12;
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
///
/// Newton needs positive curvature of |p - r(t)|^2, which fails where the path stands still
/// (the butterfly at t = 0 and t = T, the ramped circle at t = 0) or overshoots; the scan
/// (128 intervals, each interval where the distance turns from falling to rising refined by
/// safeguarded Newton) then returns the nearest point of the window. When Newton converges
/// its local minimum is the answer even if the window holds a nearer one. The sign uses the
/// direction of travel at the nearest point: v, or where v = 0 the first non-zero of a, j
/// (a reversed when arriving at the end of the path), or a short chord of the path.
/// Costs about 5 evaluations of the path per call when tracking; allocates nothing.
/// Throws std::invalid_argument for a non-finite t_guess or invalid options; a non-finite p
/// (a diverged simulation) gives a NaN distance.
ContourPoint contour_error(const Trajectory& path, const Eigen::Vector2d& p, double t_guess,
                           const ContourErrorOptions& options = {});

/// Tangential approximation: component of the tracking error (p - r) normal to the
/// reference velocity at the same instant [m], signed as above. An extra metric only.
/// Where the reference stands still the direction of leaving it (a, else j) is used; with
/// no direction at all the result is |p - r|.
double contour_error_tangential(const PathSample& reference, const Eigen::Vector2d& p);

/// Circular approximation: distance from p to the osculating circle of the reference at the
/// same instant [m], signed as above; falls back to the tangential one on straight pieces
/// (computed in a form that tends to it continuously as the curvature vanishes) and where
/// the reference stands still.
double contour_error_circular(const PathSample& reference, const Eigen::Vector2d& p);

}  // namespace feedtune
