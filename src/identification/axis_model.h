#pragma once
// The model that identification fits, per axis (the simulator's plant plus a bias and an
// optional Stribeck term):
//
//     m q'' + c q' + L f(q') + S exp(-(q'/v_st)^2) f(q') + d = tau
//
// m mass [kg], c viscous friction [N s/m], L Coulomb friction [N], d a constant bias force
// [N] (the plant's disturbance d, opposing positive motion), S the Stribeck excess of static
// over Coulomb friction [N] (optional) with a fixed Stribeck velocity v_st [m/s], and f the
// simulator's friction shape (tanh(v / v_s) by default, v_s fixed, 1e-5 m/s).
//
// Parameters are a flat array in the order of ModelParameter. The acceleration goes through
// feedtune::axis_acceleration (plant/feed_drive.h) so that identification and simulation
// share one definition; everything is templated on the scalar type for ceres::Jet autodiff.

#include "core/rk4.h"
#include "plant/feed_drive.h"

#include <cmath>
#include <string>

namespace feedtune {

/// Index of each identified parameter in the parameter array.
enum ModelParameter : int {
  kMassIndex = 0,
  kViscousIndex = 1,
  kCoulombIndex = 2,
  kBiasIndex = 3,
  kStribeckIndex = 4
};

/// Largest number of parameters per axis (with the Stribeck term).
inline constexpr int kMaxModelParameters = 5;

struct AxisModelOptions {
  FrictionModel friction;                   ///< shape and v_s of f(v); v_s is fixed, not fitted
  bool stribeck = false;                    ///< fit S (v_st fixed)
  double stribeck_velocity_m_per_s = 1e-3;  ///< v_st [m/s]
  int substeps = 4;                         ///< RK4 steps per sample when simulating
  int parameter_count() const { return stribeck ? 5 : 4; }
};

/// JSON-style name with unit of parameter i ("mass_kg", ...).
std::string parameter_name(int index);
/// Unit of parameter i ("kg", "N s/m", "N").
std::string parameter_unit(int index);

/// The friction-like force S exp(-(v/v_st)^2) f(v) of the Stribeck term; zero without it.
template <typename T>
T stribeck_force(const AxisModelOptions& o, const T* theta, const T& velocity) {
  using std::exp;
  if (!o.stribeck) return T(0.0);
  const T ratio = velocity / T(o.stribeck_velocity_m_per_s);
  return theta[kStribeckIndex] * exp(-ratio * ratio) * friction_shape(o.friction, velocity);
}

/// q'' [m/s^2] of the model for physical parameters theta.
template <typename T>
T model_acceleration(const AxisModelOptions& o, const T* theta, const T& /*position*/,
                     const T& velocity, const T& force) {
  AxisParametersT<T> p;
  p.mass = theta[kMassIndex];
  p.viscous = theta[kViscousIndex];
  p.coulomb = theta[kCoulombIndex];
  // The bias is the only disturbance: the exogenous-force form of the plant's acceleration.
  return axis_acceleration(p, o.friction, theta[kBiasIndex], velocity,
                           T(force - stribeck_force(o, theta, velocity)));
}

/// The force [N] the model needs for a given velocity and acceleration (equation error).
template <typename T>
T model_force(const AxisModelOptions& o, const T* theta, const T& velocity, const T& acceleration) {
  AxisParametersT<T> p;
  p.mass = theta[kMassIndex];
  p.viscous = theta[kViscousIndex];
  p.coulomb = theta[kCoulombIndex];
  return p.mass * acceleration + friction_force(p, o.friction, velocity) +
         stribeck_force(o, theta, velocity) + theta[kBiasIndex];
}

/// Advances (q, v) over one sample interval ts with the force held (zero-order hold), by
/// o.substeps steps of the one RK4 (core/rk4.h): the simulator's scheme, stage for stage.
template <typename T>
void model_step(const AxisModelOptions& o, const T* theta, double force, double ts, T& q, T& v) {
  const double h = ts / o.substeps;
  const T tau(force);
  const auto rate = [&](double, const AxisMotion<T>& x) {
    return AxisMotion<T>{x.v, model_acceleration(o, theta, x.q, x.v, tau)};
  };
  AxisMotion<T> x{q, v};
  for (int s = 0; s < o.substeps; ++s) x = rk4_step(rate, 0.0, x, h);
  q = x.q;
  v = x.v;
}

}  // namespace feedtune
