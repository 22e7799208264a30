#pragma once
// Per-axis signal structs passed between trajectory, sensors, controller and simulator.

namespace feedtune {

/// Largest number of independent axes one simulation carries (fixed so the hot loop
/// uses stack arrays only).
inline constexpr int kMaxAxes = 4;

/// Reference of one axis at one instant.
struct AxisReference {
  double position = 0.0;      ///< [m]
  double velocity = 0.0;      ///< [m/s]
  double acceleration = 0.0;  ///< [m/s^2]
  double jerk = 0.0;          ///< [m/s^3]
};

/// What the controller of one axis sees of the machine at a sample instant.
struct AxisMeasurement {
  double position = 0.0;      ///< [m]
  double velocity = 0.0;      ///< [m/s]
  double acceleration = 0.0;  ///< [m/s^2] true (ideal sensors) or estimated
};

/// What the actuator did with the previous command of one axis (for anti-windup).
struct AxisActuatorFeedback {
  double commanded = 0.0;  ///< last force the controller asked for [N]
  double applied = 0.0;    ///< last force the actuator delivered after its limit [N]
  bool saturated() const { return commanded != applied; }
};

/// sig(x)^y = |x|^y sgn(x), the signed power used throughout sliding-mode control.
/// Branch-free so that vectorised batch evaluation stays possible.
double signed_power(double x, double y);

/// sgn(x) in {-1, 0, 1}.
constexpr double sign(double x) { return static_cast<double>((0.0 < x) - (x < 0.0)); }

}  // namespace feedtune
