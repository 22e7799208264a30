#pragma once
// User paths: sampled (t, x, y) points made into a smooth trajectory.

#include "trajectory/trajectory.h"

#include <string>
#include <vector>

namespace feedtune {

/// A path through the points (t_k, x_k, y_k), interpolated per axis by a C2 cubic spline
/// (see the implementation file's comment for the end conditions). Velocity, acceleration and
/// jerk are the spline's analytic derivatives: jerk is piecewise constant. Time starts at
/// t_0 (shifted to 0). Throws InputError (source names the origin) when fewer than 4 points
/// are given, times are not strictly increasing or a value is not finite.
TrajectoryPtr make_user_path(const std::vector<double>& t, const std::vector<Eigen::Vector2d>& p,
                             const std::string& source);

/// Reads a CSV with a header naming columns t, x, y (in that order or any order; extra
/// columns are ignored), positions in metres, time in seconds. Throws InputError naming the
/// file, line and column for a missing file, missing column, unparsable or non-finite value,
/// short row, non-increasing time or fewer than 4 points.
TrajectoryPtr load_user_path(const std::string& csv_file);

}  // namespace feedtune
