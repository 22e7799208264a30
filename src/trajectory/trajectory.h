#pragma once
// Reference trajectories: pure functions of time for a two-axis (X-Y) motion.
//
// A Trajectory is a const description. Time is also the path parameter: the contour
// error searches along t for the nearest point of the path (see metrics/contour_error.h).

#include <Eigen/Core>

#include <memory>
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
};

using TrajectoryPtr = std::shared_ptr<const Trajectory>;

}  // namespace feedtune
