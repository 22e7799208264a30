#pragma once
// User paths: sampled (t, x, y) points made into a smooth trajectory. Reading them from a CSV
// file is io/user_path_csv.h: the trajectory holds no file format.

#include "trajectory/trajectory.h"

#include <string>
#include <vector>

namespace feedtune {

/// A path through the points (t_k, x_k, y_k), interpolated per axis by a C2 cubic spline
/// (see the implementation file's comment for the end conditions). Velocity, acceleration and
/// jerk are the spline's analytic derivatives: jerk is piecewise constant. Time starts at
/// t_0 (shifted to 0). Throws InputError (source names the origin) when fewer than 4 points
/// are given, times are not strictly increasing or a value is not finite.
/// The end conditions are not-a-knot: no assumption about the motion at the ends, O(h^4)
/// position accuracy up to them, and cubics reproduced exactly. Like any interpolating
/// spline it overshoots near corners and sudden stops in the samples: a polyline should be
/// sampled with a smooth time law (for example a smoothstep into and out of each corner)
/// densely enough that the samples themselves are smooth.
/// The InputError field reads "point 3, y" (1-based). Throws std::invalid_argument when t
/// and p differ in length (a programming error, not bad input).
TrajectoryPtr make_user_path(const std::vector<double>& t, const std::vector<Eigen::Vector2d>& p,
                             const std::string& source);

}  // namespace feedtune
