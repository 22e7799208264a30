#include "plant/feed_drive_plant.h"

#include "lanes/kernels.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace feedtune {

namespace {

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
                             double ts, int substeps, AxisEnergy* energy,
                             PlantEnergy& plant_energy) const {
  const PlantLane lane{this, &state, force, dist, energy, &plant_energy};
  advance_lanes(std::span<const PlantLane>(&lane, 1), ts, substeps);
}

void FeedDrivePlant::advance_lanes(std::span<const PlantLane> lanes, double ts,
                                   int substeps) const {
  // Idle lanes (fewer runs than kMaxLanes) repeat lane 0; their results are not stored.
  const std::size_t runs = lanes.size();
  const auto lane = [&](std::size_t l) -> const PlantLane& { return lanes[l < runs ? l : 0]; };
  const auto drive_of = [&](std::size_t l) -> const FeedDrive& {
    return static_cast<const FeedDrivePlant*>(lane(l).plant)->drive_;
  };
  const double h = ts / substeps;
  for (int i = 0; i < drive_.axis_count(); ++i) {
    const auto a = static_cast<std::size_t>(i);
    FeedDriveAxisLanes axis;
    axis.friction = friction_lanes([&](std::size_t l) -> const AxisParameters& { return drive_of(l).axes[a]; },
                                   [&](std::size_t l) -> const FrictionModel& { return drive_of(l).friction; });
    for (std::size_t l = 0; l < kMaxLanes; ++l) {
      const PlantLane& run = lane(l);
      const AxisDisturbance& d = run.disturbance[i];
      axis.mass[l] = drive_of(l).axes[a].mass;
      axis.exogenous[l] = d.exogenous;
      axis.k_q[l] = d.k_q;
      axis.k_v[l] = d.k_v;
      axis.k_a[l] = d.k_a;
      axis.force[l] = run.force[i];
      axis.q[l] = (*run.state)[2 * a];
      axis.v[l] = (*run.state)[2 * a + 1];
    }
    advance_feed_drive_axis(runs, axis, h, substeps);
    for (std::size_t l = 0; l < runs; ++l) {
      PlantState& state = *lanes[l].state;
      state[2 * a] = axis.q[l];
      state[2 * a + 1] = axis.v[l];
      AxisEnergy& e = lanes[l].energy[i];
      e.mechanical += axis.mechanical[l];
      e.no_regen_mechanical += axis.no_regen[l];
      e.viscous += axis.viscous_work[l];
      e.coulomb += axis.coulomb_work[l];
      e.disturbance += axis.disturbance_work[l];
    }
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
