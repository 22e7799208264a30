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
/// The end conditions are not-a-knot: no assumption about the motion at the ends, O(h^4)
/// position accuracy up to them, and cubics reproduced exactly. Like any interpolating
/// spline it overshoots near corners and sudden stops in the samples: a polyline should be
/// sampled with a smooth time law (for example a smoothstep into and out of each corner)
/// densely enough that the samples themselves are smooth.
/// The InputError field reads "point 3, y" (1-based). Throws std::invalid_argument when t
/// and p differ in length (a programming error, not bad input).
TrajectoryPtr make_user_path(const std::vector<double>& t, const std::vector<Eigen::Vector2d>& p,
                             const std::string& source);

/// Reads a CSV with a header naming columns t, x, y (in that order or any order; extra
/// columns are ignored), positions in metres, time in seconds. Throws InputError naming the
/// file, line and column for a missing file, missing column, unparsable or non-finite value,
/// short row, non-increasing time or fewer than 4 points.
/// Format: plain comma-separated text without quoting; column names are matched ignoring
/// case and surrounding blanks (a name given twice is an error); blank lines and lines
/// starting with '#' are skipped anywhere; CRLF line ends are accepted. Numbers are parsed
/// independently of the locale; a leading '+' is allowed. The InputError field reads
/// "line 7, column x" (1-based line numbers of the file), or "line 1" for the header.
TrajectoryPtr load_user_path(const std::string& csv_file);

}  // namespace feedtune
