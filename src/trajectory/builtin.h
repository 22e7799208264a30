#pragma once
// Built-in reference trajectories (their JSON and shapes: scenarios/README.md, "trajectory"). All derivatives are analytic.

#include "trajectory/trajectory.h"

#include <optional>

namespace feedtune {

/// One closed period of Fay's butterfly without the sin^5(u/12) term, starting at the origin:
///   r(u) = exp(cos u) - 2 cos 4u,  x = A sin(u) r(u),  y = A (cos(u) r(u) - (e - 2)),
///   u = 2 pi S(t/T),  S(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5.
/// It starts and ends at rest at the origin (v = a = 0, jerk along +x). With the defaults it
/// spans x in [-29.06, 29.06] mm, y in [-25.26, 24.11] mm; peak |y'| 87.9 mm/s, peak path
/// speed 95.3 mm/s (t = 4.66 s), peak |a| 0.472 m/s^2 (t = 5 s); path length 356 mm.
/// Throws std::invalid_argument unless period and amplitude are finite and positive.
struct ButterflyOptions {
  double period_s = 10.0;      ///< T [s]
  double amplitude_m = 0.010;  ///< A [m]
};
TrajectoryPtr make_butterfly(const ButterflyOptions& options);

/// Paper 001's circle: x = R sin(2 pi f phi(t)), y = R cos(2 pi f phi(t)) - R.
/// Without ramp-in, phi(t) = t and the motion starts with a velocity step (2 pi f R).
/// With ramp-in time Tr > 0, phi(t) = Tr g(t/Tr) for t < Tr with g' the quintic smoothstep
/// (so speed, acceleration and jerk start from zero), and phi(t) = t - Tr/2 afterwards.
/// The join at Tr is continuous up to the jerk. The ramp is part of duration_s, so a ramped
/// circle covers f (duration - Tr/2) turns. The default is no ramp, as in paper 001.
/// Throws std::invalid_argument unless R, f, duration are finite and positive and
/// 0 <= Tr <= duration.
/// The circle starts at its top, (0, 0), with its centre at (0, -R); `clockwise` (the default,
/// paper 001's) first moves along +x, counter-clockwise mirrors x (x = -R sin(...)).
/// It reports its geometry (Trajectory::circle) for the ballbar metrics.
struct CircleOptions {
  double radius_m = 0.02;     ///< R [m]
  double frequency_hz = 1.0;  ///< f [Hz]
  double duration_s = 1.0;    ///< [s]
  double ramp_in_s = 0.0;     ///< Tr [s]; 0 means no ramp (velocity step at t = 0)
  bool clockwise = true;      ///< the direction of travel
};
TrajectoryPtr make_circle(const CircleOptions& options);

/// Paper 001's heart curve, which the paper calls a "cardioid" (the true cardioid is
/// make_cardioid), th = 2 pi t / period:
///   x = 0.06 sin^3(th),  y = 0.065 cos th - 0.025 cos 2th - 0.01 cos 3th - 0.005 cos 4th - 0.025.
/// It starts at its cusp, the origin, at rest (v = 0, a along +y) and moves at constant th'.
/// Throws std::invalid_argument unless period, duration and scale are finite and positive.
struct HeartOptions {
  double period_s = 4.0;    ///< [s]
  double duration_s = 4.0;  ///< [s]
  double scale = 1.0;       ///< multiplies every coefficient (1 = the paper's size)
};
TrajectoryPtr make_heart(const HeartOptions& options);

/// The true cardioid r = a (1 - cos th) in polar form about its cusp, which sits at the origin:
///   x = a (1 - cos th) cos th,  y = a (1 - cos th) sin th,
///   th(t) = 2 pi (D / T) S(t / D),  S(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7 (septic smoothstep),
/// with a = size_m, T = period_s and D = duration_s (one period when unset). It is not what
/// paper 001 calls its "cardioid": that is the heart curve (make_heart).
/// The curve runs counter-clockwise (its inside on the left) from the cusp at the origin, over
/// x in [-2a, a/4], y in [-3 sqrt(3)/4 a, 3 sqrt(3)/4 a], length 8a per traversal. One
/// smoothstep over the whole motion times D / T traversals, so the mean rate is one traversal
/// per T and the motion starts and ends at rest: velocity, acceleration and jerk are exactly
/// zero at t = 0 and t = D (S', S'', S''' vanish there). It ends at the cusp when D is a whole
/// number of periods. The cusp (q'(th) = 0 at th = 0, 2 pi, ...): the path arrives along -x
/// below the x axis and leaves along +x above it, |y| ~ sqrt(2 / a) x^(3/2); when D > T the
/// motion passes it between traversals at zero velocity with its acceleration along +x.
/// Nothing needs declaring for the contour error: its search is local in path time
/// (metrics/contour_error.h). At the ends the two branches of the cusp are a whole motion
/// apart in time, so a point near the cusp keeps the branch of its time guess. At a cusp
/// passed between traversals both branches fall inside one search window: a guess at the
/// foot's time or farther from the cusp keeps its branch, one between the foot and the cusp
/// may get the nearer branch of the window (as at the heart's cusps).
/// With the defaults (D = T) the peak path speed is 68.7 mm/s, at th = pi, t = D/2
/// (|q'(th)| = 2a |sin(th/2)|, th'(D/2) = (2 pi / T) 35/16). The motion lingers at the cusp:
/// th ~ 70 pi (t / D)^4 and |r| ~ a th^2 / 2 there, 7.7 um at t = 0.5 s with the defaults.
/// Throws std::invalid_argument unless size, period and (if set) duration are finite and
/// positive.
struct CardioidOptions {
  double size_m = 0.010;               ///< a [m]
  double period_s = 4.0;               ///< T: mean time of one traversal [s]
  std::optional<double> duration_s{};  ///< D [s]; unset means one period
};
TrajectoryPtr make_cardioid(const CardioidOptions& options);

/// A position step for linear analysis: r(t) = 0 before time_s, size_m from time_s on (velocity,
/// acceleration and jerk are zero: the feedforward sees no motion). A point-to-point move
/// (Trajectory::move) with t_start = t_end = time_s.
/// Throws std::invalid_argument unless the sizes are finite, time_s >= 0 and duration_s > time_s.
struct StepOptions {
  Eigen::Vector2d size_m = Eigen::Vector2d(1e-3, 0.0);  ///< [m] per axis
  double time_s = 0.01;                                 ///< [s]
  double duration_s = 0.5;                              ///< [s]
};
TrajectoryPtr make_step(const StepOptions& options);

/// A seven-segment jerk-limited point-to-point move along the straight line from `from_m` to
/// `to_m`: jerk +J, 0, -J, cruise, -J, 0, +J on the path length s, the axes synchronised
/// (x_i = from_i + u_i s with u the unit direction). The path limits are the tightest of the
/// axes': V = min_i v_i / |u_i| (likewise A, J), so the axis that needs longest sets the time,
/// the other follows scaled by u, and no axis exceeds its own limits. (When one axis binds the
/// velocity and the other the acceleration or jerk, the move takes longer than either axis
/// would alone: the straight line is kept.) When the move is too
/// short to reach V (or A) the peak velocity (acceleration) is lowered, keeping J. The move
/// starts at start_time_s and is followed by hold_s at rest (duration = start + move + hold).
/// Throws std::invalid_argument unless the limits are finite and positive, the points finite
/// and distinct, and the times finite and >= 0.
struct SCurveOptions {
  Eigen::Vector2d from_m = Eigen::Vector2d::Zero();                       ///< [m]
  Eigen::Vector2d to_m = Eigen::Vector2d(0.01, 0.0);                      ///< [m]
  Eigen::Vector2d max_velocity_m_per_s = Eigen::Vector2d(0.1, 0.1);       ///< per axis [m/s]
  Eigen::Vector2d max_acceleration_m_per_s2 = Eigen::Vector2d(2.0, 2.0);  ///< per axis [m/s^2]
  Eigen::Vector2d max_jerk_m_per_s3 = Eigen::Vector2d(100.0, 100.0);      ///< per axis [m/s^3]
  double start_time_s = 0.01;  ///< rest before the move [s]
  double hold_s = 0.2;         ///< rest after the move [s]
};
TrajectoryPtr make_s_curve(const SCurveOptions& options);

/// The corrected implicit function of the heart curve (paper 001 prints it with a typo), f = 0 on the curve.
/// Only meaningful for scale = 1.
double heart_implicit_function(double x, double y);

}  // namespace feedtune
