#include "plant/feed_drive_plant.h"

#include "core/rk4.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace feedtune {

namespace {

// Axis state augmented with the energy quadratures integrated alongside it. Plain scalars,
// not an Eigen 7-vector: the vector's unaligned fill and aligned reads stalled store-to-load
// forwarding on every RK4 stage (about 50 ns per axis-step, measured by the benchmark).
struct AxisAugmentedState {
  double q, v, mechanical, no_regen, viscous, coulomb, disturbance;

  friend AxisAugmentedState operator+(const AxisAugmentedState& a, const AxisAugmentedState& b) {
    return {a.q + b.q,           a.v + b.v,         a.mechanical + b.mechanical,
            a.no_regen + b.no_regen, a.viscous + b.viscous, a.coulomb + b.coulomb,
            a.disturbance + b.disturbance};
  }
  friend AxisAugmentedState operator*(double h, const AxisAugmentedState& k) {
    return {h * k.q,       h * k.v,       h * k.mechanical, h * k.no_regen,
            h * k.viscous, h * k.coulomb, h * k.disturbance};
  }
};

// RK4's stability interval on the negative real axis is about [-2.785, 0]; stay inside it
// with margin for the smooth friction's stiff slope L / (m v_s) near zero speed.
constexpr double kRk4StiffnessMargin = 2.5;

}  // namespace

FeedDrivePlant::FeedDrivePlant(FeedDrive drive) : drive_(std::move(drive)) {}

std::string FeedDrivePlant::channel_name(int channel) const {
  static const char* names[kMaxAxes] = {"x", "y", "z", "w"};
  return names[channel];
}

std::string FeedDrivePlant::validate(double substep_s) const {
  if (const std::string err = feedtune::validate(drive_); !err.empty()) return err;
  if (drive_.axis_count() > 2) {
    return fmt::format("{} axes: the trajectories are two-dimensional (1 or 2 axes)",
                       drive_.axis_count());
  }
  if (drive_.friction.shape == FrictionShape::kSmooth) {
    for (int i = 0; i < drive_.axis_count(); ++i) {
      const AxisParameters& p = drive_.axes[static_cast<std::size_t>(i)];
      const double slope = (p.viscous + p.coulomb / drive_.friction.velocity_scale) / p.mass;
      if (slope * substep_s > kRk4StiffnessMargin) {
        return fmt::format(
            "axis {}: smooth Coulomb friction is too stiff for the sub-step {} s (slope {:.3g} "
            "1/s x step = {:.3g} > {}): raise substeps or friction velocity_scale",
            i, substep_s, slope, slope * substep_s, kRk4StiffnessMargin);
      }
    }
  }
  return {};
}

void FeedDrivePlant::channel_references(const PathSample& s, AxisReference* out) const {
  for (int i = 0; i < drive_.axis_count(); ++i) {
    out[i] = AxisReference{s.position[i], s.velocity[i], s.acceleration[i], s.jerk[i]};
  }
}

PlantState FeedDrivePlant::rest_state(const double* positions) const {
  PlantState x{};
  for (int i = 0; i < drive_.axis_count(); ++i) {
    x[static_cast<std::size_t>(2 * i)] = positions[i];
  }
  return x;
}

void FeedDrivePlant::channel_kinematics(const PlantState& x, const double* force,
                                        const AxisDisturbance* d, AxisMeasurement* out,
                                        bool acceleration) const {
  for (int i = 0; i < drive_.axis_count(); ++i) {
    const auto a = static_cast<std::size_t>(i);
    const double q = x[2 * a], v = x[2 * a + 1];
    out[i] = AxisMeasurement{
        q, v,
        acceleration ? axis_acceleration(drive_.axes[a], drive_.friction, d[i], q, v, force[i])
                     : 0.0};
  }
}

Eigen::Vector2d FeedDrivePlant::contour_point(const PlantState& x) const {
  return {x[0], x[2]};
}

void FeedDrivePlant::advance(PlantState& state, const double* force, const AxisDisturbance* dist,
                             double ts, int substeps, AxisEnergy* energy, PlantEnergy&) const {
  const double h = ts / substeps;
  const FrictionModel& friction = drive_.friction;
  for (int i = 0; i < drive_.axis_count(); ++i) {
    const auto a = static_cast<std::size_t>(i);
    const AxisParameters& p = drive_.axes[a];
    const AxisDisturbance& d = dist[i];
    const double tau = force[i];
    // Stage rate; the friction shape is evaluated once and shared by the acceleration and
    // the Coulomb power (tanh is the costliest operation of the loop).
    const auto rate = [&](double, const AxisAugmentedState& x) {
      const double f = friction_shape(friction, x.v);
      const double coulomb = p.coulomb * f;
      const double acc =
          (tau - (p.viscous * x.v + coulomb) - d.exogenous - d.k_q * x.q - d.k_v * x.v) /
          (p.mass + d.k_a);
      const double power = tau * x.v;
      return AxisAugmentedState{x.v,
                                acc,
                                power,
                                std::max(power, 0.0),
                                p.viscous * x.v * x.v,
                                coulomb * x.v,
                                (d.exogenous + d.k_q * x.q + d.k_v * x.v + d.k_a * acc) * x.v};
    };
    AxisAugmentedState x{state[2 * a], state[2 * a + 1], 0.0, 0.0, 0.0, 0.0, 0.0};
    for (int s = 0; s < substeps; ++s) x = rk4_step(rate, 0.0, x, h);
    state[2 * a] = x.q;
    state[2 * a + 1] = x.v;
    AxisEnergy& e = energy[i];
    e.mechanical += x.mechanical;
    e.no_regen_mechanical += x.no_regen;
    e.viscous += x.viscous;
    e.coulomb += x.coulomb;
    e.disturbance += x.disturbance;
  }
}

void FeedDrivePlant::ideal_forces(const AxisReference* r, const AxisDisturbance* dist,
                                  double* force) const {
  for (int i = 0; i < drive_.axis_count(); ++i) {
    const AxisParameters& p = drive_.axes[static_cast<std::size_t>(i)];
    const AxisDisturbance& d = dist[i];
    force[i] = p.mass * r[i].acceleration + friction_force(p, drive_.friction, r[i].velocity) +
               d.exogenous + d.k_q * r[i].position + d.k_v * r[i].velocity +
               d.k_a * r[i].acceleration;
  }
}

double FeedDrivePlant::stored_energy(const PlantState& x, const AxisDisturbance* d) const {
  double e = 0.0;
  for (int i = 0; i < drive_.axis_count(); ++i) {
    const auto a = static_cast<std::size_t>(i);
    e += 0.5 * (drive_.axes[a].mass + d[i].k_a) * x[2 * a + 1] * x[2 * a + 1];
  }
  return e;
}

void FeedDrivePlant::channel_kinetic_change(const PlantState& x, const AxisDisturbance* d,
                                            AxisEnergy* energy) const {
  // The machine starts at rest (rest_state), so the change is the final kinetic energy.
  for (int i = 0; i < drive_.axis_count(); ++i) {
    const auto a = static_cast<std::size_t>(i);
    const double v = x[2 * a + 1];
    energy[i].kinetic_change = 0.5 * (drive_.axes[a].mass + d[i].k_a) * (v * v - 0.0);
  }
}

PlantPtr FeedDrivePlant::with_mismatch(const ParameterMismatch& mismatch,
                                       const std::vector<int>& channels) const {
  return std::make_shared<const FeedDrivePlant>(apply_mismatch(drive_, mismatch, channels));
}

const FeedDrive& as_feed_drive(const Plant& plant) {
  const auto* drive = dynamic_cast<const FeedDrivePlant*>(&plant);
  if (!drive) throw std::invalid_argument("expected a feed drive, got the " + plant.model());
  return drive->drive();
}

}  // namespace feedtune
