#pragma once
// Built-in reference trajectories (notes section 3). All derivatives are analytic.

#include "trajectory/trajectory.h"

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
struct CircleOptions {
  double radius_m = 0.02;     ///< R [m]
  double frequency_hz = 1.0;  ///< f [Hz]
  double duration_s = 1.0;    ///< [s]
  double ramp_in_s = 0.0;     ///< Tr [s]; 0 means no ramp (velocity step at t = 0)
};
TrajectoryPtr make_circle(const CircleOptions& options);

/// Paper 001's "cardioid" (really the heart curve), th = 2 pi t / period:
///   x = 0.06 sin^3(th),  y = 0.065 cos th - 0.025 cos 2th - 0.01 cos 3th - 0.005 cos 4th - 0.025.
/// It starts at its cusp, the origin, at rest (v = 0, a along +y) and moves at constant th'.
/// Throws std::invalid_argument unless period, duration and scale are finite and positive.
struct HeartOptions {
  double period_s = 4.0;    ///< [s]
  double duration_s = 4.0;  ///< [s]
  double scale = 1.0;       ///< multiplies every coefficient (1 = the paper's size)
};
TrajectoryPtr make_heart(const HeartOptions& options);

/// The corrected implicit function of the heart curve (notes section 3), f = 0 on the curve.
/// Only meaningful for scale = 1.
double heart_implicit_function(double x, double y);

}  // namespace feedtune
