#pragma once
// Plant: the simulated machine as the engine sees it, whatever its mechanics.
//
// A plant has `channels()` actuated channels (the feed drive's axes, the gantry's carriages
// x1, x2, y), each with a motor force [N] in and a position sensor out, and an end effector
// that follows the path in the plane. The engine (sim/simulator.h) drives any plant through
// this interface: it asks for the channels' references along the path, the true channel
// kinematics the sensors read, the end-effector point the contour error is measured at, and
// one sample interval of motion with the forces held.
//
// Why a small abstract base and not a template concept: the model is chosen at run time from
// a scenario file and a study mixes both machines in one batch, and the engine calls the
// plant once per sample interval (never per integration stage), so the virtual call costs a
// few nanoseconds against the microsecond of RK4 work inside it. Each model's dynamics stay
// free function templates on the scalar type (feed_drive.h, gantry_dynamics.h), so the same
// code serves double in the simulator and ceres::Jet in identification, integrated by the
// one RK4 step of core/rk4.h.

#include "core/signals.h"
#include "plant/feed_drive.h"
#include "trajectory/trajectory.h"

#include <Eigen/Core>

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace feedtune {

/// Energy terms of one channel over a run [J].
struct AxisEnergy {
  double copper = 0.0;         ///< integral Z (tau/Ku)^2 dt
  double mechanical = 0.0;     ///< integral tau x' dt (negative parts are regenerated)
  double no_regen_mechanical = 0.0;  ///< integral max(tau x', 0) dt
  double ideal = 0.0;          ///< copper + mechanical of the force that tracks exactly
  // Balance terms of the channel's friction and disturbance.
  double viscous = 0.0;        ///< integral c x'^2 dt
  double coulomb = 0.0;        ///< integral L f(x') x' dt
  double disturbance = 0.0;    ///< integral d x' dt
  /// Feed drive: (1/2) m (q'(T)^2 - q'(0)^2) of the axis. Gantry: 0 (the stored energy is
  /// the machine's, not a carriage's: PlantEnergy).
  double kinetic_change = 0.0;
  double net() const { return copper + mechanical; }
  double no_regen() const { return copper + no_regen_mechanical; }
  double excess() const { return net() - ideal; }
};

/// The machine-wide terms of the energy balance
///   sum of channels' mechanical = stored_change + sum of channels' (viscous + coulomb +
///   disturbance) + internal_dissipation.
struct PlantEnergy {
  double stored_change = 0.0;         ///< kinetic plus potential energy, end minus start [J]
  double internal_dissipation = 0.0;  ///< damping inside the machine (gantry flexures) [J]
};

/// The plant's state vector: the largest model (the feed drive at kMaxAxes axes, position and
/// velocity each) fits, so the hot loop keeps it on the stack.
inline constexpr int kMaxPlantStates = 2 * kMaxAxes;
using PlantState = std::array<double, kMaxPlantStates>;

class Plant;
using PlantPtr = std::shared_ptr<const Plant>;

class Plant {
 public:
  virtual ~Plant() = default;

  /// "feed_drive" or "gantry".
  virtual std::string model() const = 0;
  virtual int channels() const = 0;
  /// Channel names in logs and results: "x", "y" (feed drive); "x1", "x2", "y" (gantry).
  virtual std::string channel_name(int channel) const = 0;
  /// One decoupled axis model per channel (mass, friction, motor): what channel controllers
  /// use for feedforward and observers for prediction. The feed drive's are its axes; the
  /// gantry's are its carriages with the masses they carry (gantry_plant.h).
  virtual const FeedDrive& channel_models() const = 0;
  /// Empty when the plant is physical and the integrator sub-step `substep_s` resolves its
  /// fastest dynamics, else the first problem.
  virtual std::string validate(double substep_s) const = 0;

  /// References of the channels for the end effector to be at `path` (position to jerk).
  virtual void channel_references(const PathSample& path, AxisReference* out) const = 0;
  /// The machine at rest with its channels at `positions`.
  virtual PlantState rest_state(const double* positions) const = 0;
  /// What ideal channel sensors read: true position, velocity and, with `acceleration`,
  /// acceleration (the forward dynamics) with the forces `force` and disturbances
  /// `disturbance` acting; without it the acceleration is left 0.
  virtual void channel_kinematics(const PlantState& x, const double* force,
                                  const AxisDisturbance* disturbance, AxisMeasurement* out,
                                  bool acceleration = true) const = 0;
  /// True when the end effector moves in the plane (contour error exists).
  virtual bool planar() const = 0;
  /// The end-effector point in the path's plane [m] (planar plants only).
  virtual Eigen::Vector2d contour_point(const PlantState& x) const = 0;

  /// Integrates one sample interval `sample_time_s` with `substeps` RK4 steps, the channel
  /// forces and disturbances held, adding each channel's energy terms to `energy` and the
  /// machine's internal dissipation to `plant`.
  virtual void advance(PlantState& x, const double* force, const AxisDisturbance* disturbance,
                       double sample_time_s, int substeps, AxisEnergy* energy,
                       PlantEnergy& plant) const = 0;
  /// Inverse dynamics: the channel forces that make the machine follow `reference` exactly
  /// under `disturbance` (the ideal energy's force).
  virtual void ideal_forces(const AxisReference* reference, const AxisDisturbance* disturbance,
                            double* force) const = 0;
  /// Kinetic plus potential energy [J] (with the disturbance's added mass, if any).
  virtual double stored_energy(const PlantState& x, const AxisDisturbance* disturbance) const = 0;
  /// Per-channel kinetic energy change, where the model can split it (feed drive).
  virtual void channel_kinetic_change(const PlantState& x, const AxisDisturbance* disturbance,
                                      AxisEnergy* energy) const = 0;

  /// Names of the true state's entries for logs (beyond the channels' own columns); the
  /// gantry's q_X, q_Theta, q_Y, qd_X, qd_Theta, qd_Y, the feed drive none.
  virtual std::vector<std::string> state_names() const = 0;
  virtual void state_values(const PlantState& x, double* out) const = 0;

  /// This plant with `mismatch` applied to the listed channels (empty: all).
  virtual PlantPtr with_mismatch(const ParameterMismatch& mismatch,
                                 const std::vector<int>& channels) const = 0;
};

}  // namespace feedtune
