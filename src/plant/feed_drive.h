#pragma once
// Biaxial (or N-axis) feed drive with independent axes (paper 000, eq. (3)), per axis i:
//
//     m q'' + c q' + L f(q') + d = tau
//
// m mass [kg], c viscous friction [N s/m], L Coulomb friction [N], f the friction shape
// (below), d the disturbance force [N], tau the applied motor force [N].
//
// The dynamics are templated on the scalar type so the same code serves double and
// ceres::Jet (autodiff for identification). Parameters are plain named structs: the
// nominal set is what controllers know, the true set is what the simulated machine is.

#include <cmath>
#include <string>
#include <vector>

namespace feedtune {

/// Mechanical parameters of one axis.
template <typename T>
struct AxisParametersT {
  T mass{88.08};           ///< m [kg]
  T viscous{467.20};       ///< c [N s/m]
  T coulomb{45.50};        ///< L [N]
};
using AxisParameters = AxisParametersT<double>;

/// Motor constants of one axis, used only by the energy model (paper 000 Table 2).
struct MotorConstants {
  double force_constant = 124.76;  ///< Ku [N/A]
  double resistance = 10.0;        ///< Z [ohm]
};

/// How Coulomb friction L f(v) is evaluated.
///
/// kSmooth (default): f(v) = tanh(v / v_s). Continuous, so fixed-step RK4 keeps its order;
///   below |v| ~ v_s the friction acts as a stiff viscous term of slope L / v_s, which the
///   simulator checks against the sub-step size (see Simulator validation). With
///   v_s = 1e-5 m/s the force is within 1% of L above 26 um/s.
/// kSign: the literal sgn(v). Discontinuous at v = 0: at fixed step the axis chatters
///   around zero speed at reversals. Offered for comparison with the paper only.
enum class FrictionShape { kSmooth, kSign };

struct FrictionModel {
  FrictionShape shape = FrictionShape::kSmooth;
  double velocity_scale = 1e-5;  ///< v_s [m/s], used by kSmooth
};

/// f(v) of the friction model.
template <typename T>
T friction_shape(const FrictionModel& model, const T& velocity) {
  using std::tanh;
  if (model.shape == FrictionShape::kSign) {
    return T(velocity > T(0) ? 1.0 : (velocity < T(0) ? -1.0 : 0.0));
  }
  return tanh(velocity / T(model.velocity_scale));
}

/// The disturbance acting on one axis over one sample interval, split into an exogenous
/// force (held over the interval) and a linear state-feedback part (evaluated at every
/// integration stage): d = exogenous + k_q q + k_v q' + k_a q''.
/// The k_a term adds to the effective mass (paper 000's literal disturbance form).
template <typename T>
struct AxisDisturbanceT {
  T exogenous{0};  ///< [N]
  T k_q{0};        ///< [N/m]
  T k_v{0};        ///< [N s/m]
  T k_a{0};        ///< [kg]
};
using AxisDisturbance = AxisDisturbanceT<double>;

/// The total non-inertial force opposing the motion: c v + L f(v) [N].
template <typename T>
T friction_force(const AxisParametersT<T>& p, const FrictionModel& friction, const T& velocity) {
  return p.viscous * velocity + p.coulomb * friction_shape(friction, velocity);
}

/// q'' of one axis [m/s^2], solving m q'' + c q' + L f(q') + d = tau for q''.
template <typename T>
T axis_acceleration(const AxisParametersT<T>& p, const FrictionModel& friction,
                    const AxisDisturbanceT<T>& d, const T& position, const T& velocity,
                    const T& force) {
  const T rhs = force - friction_force(p, friction, velocity) - d.exogenous - d.k_q * position -
                d.k_v * velocity;
  return rhs / (p.mass + d.k_a);
}

/// q'' of one axis with an exogenous force only (no state feedback, k_q = k_v = k_a = 0):
/// bit for bit the value of axis_acceleration with those terms zero (x - 0 q = x, m + 0 = m),
/// with less arithmetic on ceres::Jet (identification's inner loop, identification/axis_model.h).
template <typename T>
T axis_acceleration(const AxisParametersT<T>& p, const FrictionModel& friction, const T& exogenous,
                    const T& velocity, const T& force) {
  return (force - friction_force(p, friction, velocity) - exogenous) / p.mass;
}

/// One axis's motion state (q, q'), a vector space for the one RK4 step (core/rk4.h).
template <typename T>
struct AxisMotion {
  T q, v;
  friend AxisMotion operator+(const AxisMotion& a, const AxisMotion& b) { return {a.q + b.q, a.v + b.v}; }
  friend AxisMotion operator*(double h, const AxisMotion& k) { return {h * k.q, h * k.v}; }
};

/// A feed drive: one parameter set and motor per axis.
struct FeedDrive {
  std::vector<AxisParameters> axes;
  std::vector<MotorConstants> motors;
  FrictionModel friction;
  int axis_count() const { return static_cast<int>(axes.size()); }
};

/// Relative parameter mismatch: true = nominal x (1 + delta) per parameter of an axis (or a
/// gantry carriage).
struct ParameterMismatch {
  double mass = 0.0;
  double viscous = 0.0;
  double coulomb = 0.0;
};

/// The true drive for a nominal one and a mismatch on the listed axes (empty: all).
FeedDrive apply_mismatch(const FeedDrive& nominal, const ParameterMismatch& mismatch,
                         const std::vector<int>& axes);

/// Paper 000 Table 2 nominal parameters for axis 0 and axis 1.
FeedDrive paper000_feed_drive();

/// Empty string when the drive is physical, else a description of the first violation
/// (mass <= 0, negative friction, non-positive motor constants, ...).
std::string validate(const FeedDrive& drive);

}  // namespace feedtune
