#pragma once
// Reference trajectories: pure functions of time for a two-axis (X-Y) motion.
//
// A Trajectory is a const description. Time is also the path parameter: the contour
// error searches along t for the nearest point of the path (see metrics/contour_error.h).

#include <Eigen/Core>

#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace feedtune {

/// Position, velocity, acceleration and jerk of the reference at one instant.
struct PathSample {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();      ///< [m]
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();      ///< [m/s]
  Eigen::Vector2d acceleration = Eigen::Vector2d::Zero();  ///< [m/s^2]
  Eigen::Vector2d jerk = Eigen::Vector2d::Zero();          ///< [m/s^3]
};

/// A point-to-point move (step and S-curve trajectories): the reference leaves `start` at
/// t_start and rests at `end` from t_end on (t_end = t_start for a step).
struct PointToPointMove {
  Eigen::Vector2d start = Eigen::Vector2d::Zero();  ///< [m]
  Eigen::Vector2d end = Eigen::Vector2d::Zero();    ///< [m]
  double t_start = 0.0;                             ///< [s]
  double t_end = 0.0;                               ///< [s]
};

/// A circle (the ballbar view): its centre and radius, the time from which it runs at
/// constant speed (the end of any ramp-in) and the time of one turn.
struct CircleGeometry {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  ///< [m]
  double radius_m = 0.0;
  double steady_from_s = 0.0;  ///< [s]
  double turn_period_s = 0.0;  ///< [s]
};

/// A two-axis reference trajectory r(t), t in [0, duration()].
class Trajectory {
 public:
  virtual ~Trajectory() = default;
  /// Short identifier, for example "butterfly".
  virtual std::string_view name() const = 0;
  /// Length of the motion [s].
  virtual double duration() const = 0;
  /// The reference at time t [s]; t is clamped to [0, duration()].
  virtual PathSample evaluate(double t) const = 0;
  /// The move, for trajectories that are one point-to-point move (their step metrics).
  virtual std::optional<PointToPointMove> move() const { return std::nullopt; }
  /// The circle, for circular trajectories (their ballbar metrics).
  virtual std::optional<CircleGeometry> circle() const { return std::nullopt; }
};

using TrajectoryPtr = std::shared_ptr<const Trajectory>;

}  // namespace feedtune
