#pragma once
// The flexure-linked gantry (gantry_dynamics.h) as an engine plant. Channels are the carriages
// x1, x2 (the cross-arm's two ends along X) and y (the end effector along the cross-arm); the
// end effector follows the path, so the carriage references are x1 = x2 = x_ref, y = y_ref
// (zero yaw). State: q = [X, Theta, Y], q' (6 entries).
//
// The motors: force = force_constant x command per carriage. The copper loss uses the motor's
// resistance like the feed drive's; with the default 1 ohm and the command in volts read as
// amperes, the copper energy is the command energy integral u^2 dt [V^2 s].
//
// A carriage disturbance d = exogenous + k_q x + k_v x' acts on the carriage against its
// motor (generalised force J^T d). An added mass (k_a, paper 000's disturbance in its state
// form) is refused: it would couple the carriages through J^T diag(k_a) J.

#include "plant/gantry_dynamics.h"
#include "plant/plant.h"

namespace feedtune {

struct GantryMotor {
  double force_constant = 30.0;  ///< [N per command unit]
  double resistance = 1.0;       ///< [ohm], for the copper loss
};

class GantryPlant final : public Plant {
 public:
  /// Throws std::invalid_argument when the parameters are not physical.
  explicit GantryPlant(GantryParameters parameters, GantryMotor motor = {});

  const GantryParameters& parameters() const { return parameters_; }
  const GantryMotor& motor() const { return motor_; }

  std::string model() const override { return "gantry"; }
  int channels() const override { return 3; }
  std::string channel_name(int channel) const override;
  const FeedDrive& channel_models() const override { return channel_models_; }
  std::string validate(double substep_s) const override;
  void channel_references(const PathSample& path, AxisReference* out) const override;
  PlantState rest_state(const double* positions) const override;
  void channel_kinematics(const PlantState& x, const double* force,
                          const AxisDisturbance* disturbance, AxisMeasurement* out,
                          bool acceleration = true) const override;
  bool planar() const override { return true; }
  Eigen::Vector2d contour_point(const PlantState& x) const override;
  void advance(PlantState& x, const double* force, const AxisDisturbance* disturbance,
               double sample_time_s, int substeps, AxisEnergy* energy,
               PlantEnergy& plant) const override;
  void ideal_forces(const AxisReference* reference, const AxisDisturbance* disturbance,
                    double* force) const override;
  double stored_energy(const PlantState& x, const AxisDisturbance* disturbance) const override;
  void channel_kinetic_change(const PlantState&, const AxisDisturbance*,
                              AxisEnergy*) const override {}
  std::vector<std::string> state_names() const override;
  void state_values(const PlantState& x, double* out) const override;
  PlantPtr with_mismatch(const ParameterMismatch& mismatch,
                         const std::vector<int>& channels) const override;

 private:
  GantryParameters parameters_;
  GantryMotor motor_;
  FeedDrive channel_models_;
};

/// Empty when the gantry is physical, else the first violation.
std::string validate(const GantryParameters& parameters);

/// One decoupled axis per carriage: x1 carries m1 and half of the cross-arm and end effector
/// (m_ca + m_e) / 2, x2 likewise, y the end effector m_e; each with its own carriage friction
/// and the gantry's friction shape.
FeedDrive gantry_channel_models(const GantryParameters& parameters, const GantryMotor& motor);

/// The gantry linearised about a motion at constant velocity: q = q0 + q0' t + dq with
/// q0'' = 0, held by the motor forces F0 = gantry_motor_forces(q0, q0', 0, 0) (F = F0 + dF):
///   d/dt [dq; dq'] = a [dq; dq'] + b dF,  dx = position [dq; dq'],  dx' = velocity [dq; dq']
/// for the carriages' positions x and velocities x'. From M(q0) dq'' = dr with
///   dr = J0^T dF + d(J^T w0)/dq dq - J0^T Phi (J0 dq' + d(J q0')/dq dq) - dc/dq' dq'
///        - D_tau dq' - K dq,
/// w0 = F0 - f(J0 q0') the net carriage forces, Phi = diag(mu_k + L_k (1 - tanh^2(x0'/v_s)) /
/// v_s) the carriage friction's slope at the operating velocities, dc/dq' the Coriolis
/// vector's Jacobian from dM/dq (gantry_coriolis). The Coriolis vector's q-Jacobian is zero:
/// with Theta' = 0 every term of c(q, q') vanishes for all q (the X'Y' terms' coefficients
/// dM_01/dY = dM_02/dTheta = -m_e cos Theta cancel, the rest carry Theta'), so the operating
/// point must have Theta0' = 0 (the carriages x1, x2 at one velocity). The frozen position is
/// the caller's: along a constant-velocity motion M(q) drifts with X and Y, and a
/// linearisation holds near the q0 it was taken at. Throws std::invalid_argument when
/// q0'[1] != 0 or cos Theta0 <= 0.
struct GantryLinearisation {
  Eigen::Matrix<double, 6, 6> a;
  Eigen::Matrix<double, 6, 3> b;
  Eigen::Matrix<double, 3, 6> position;  ///< dx of [dq; dq']: [J0, 0]
  Eigen::Matrix<double, 3, 6> velocity;  ///< dx' of [dq; dq']: [d(J q0')/dq, J0]
  Eigen::Vector3d force;                 ///< F0 [N]
};
GantryLinearisation linearise_gantry(const GantryParameters& parameters, const Eigen::Vector3d& q0,
                                     const Eigen::Vector3d& qd0);

}  // namespace feedtune
