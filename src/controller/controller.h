#pragma once
// Controller: a const, discrete-time control law with a declared sample period, over the
// channels of a plant (the feed drive's axes, the gantry's carriages).
//
// The simulator owns the ControllerState (integrators and diagnostics) and calls
// initialize() once before the first sample, then compute() once per sample; the command
// is held (zero-order hold) until the next sample. Each channel is controlled independently
// with the same gains and that channel's nominal axis model (Plant::channel_models()).

#include "core/gain_vector.h"
#include "core/signals.h"
#include "plant/feed_drive.h"

#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace feedtune {

/// Mutable state of a controller, owned by the simulator. Axis-major flat arrays so that
/// state is copyable, comparable and loggable without knowing the controller type.
struct ControllerState {
  int axes = 0;
  int states_per_axis = 0;
  int signals_per_axis = 0;
  std::vector<double> states;   ///< integrators: states[axis * states_per_axis + k]
  std::vector<double> signals;  ///< diagnostics of the last compute (sliding variables, gains)

  double* axis_states(int axis) { return states.data() + axis * states_per_axis; }
  double* axis_signals(int axis) { return signals.data() + axis * signals_per_axis; }
};

/// Everything a controller sees at one sample instant, per axis.
struct ControllerInput {
  double time = 0.0;  ///< [s]
  std::span<const AxisReference> reference;
  std::span<const AxisMeasurement> measurement;
  std::span<const AxisActuatorFeedback> actuator;  ///< what happened to the previous command
  /// The actuator's limit |force| <= force_limit_n [N], the same on every channel; a
  /// controller may use it for anti-windup of the command it is computing.
  double force_limit_n = std::numeric_limits<double>::infinity();
};

class Controller {
 public:
  /// Throws std::invalid_argument if sample_time <= 0 or the nominal drive is not physical.
  Controller(std::string type, GainVector gains, FeedDrive nominal, double sample_time);
  virtual ~Controller() = default;
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;

  const std::string& type() const { return type_; }
  const GainVector& gains() const { return gains_; }
  const FeedDrive& nominal() const { return nominal_; }
  double sample_time() const { return sample_time_; }  ///< Ts [s]

  /// Names of the per-axis integrator states and diagnostic signals (for logs and metrics).
  virtual std::vector<std::string> state_names() const = 0;
  virtual std::vector<std::string> signal_names() const = 0;

  /// Whether compute() reads the measured acceleration (AxisMeasurement::acceleration). The
  /// simulator skips the plant's forward dynamics for ideal sensors when it does not.
  virtual bool reads_acceleration() const { return false; }

  /// A zeroed state sized for the nominal drive's axes.
  ControllerState make_state() const;
  /// Sets the initial integrator values from the situation before the first sample.
  virtual void initialize(ControllerState& state, const ControllerInput& input) const = 0;
  /// One sample: updates state, writes one force command per axis [N] into `force`.
  virtual void compute(ControllerState& state, const ControllerInput& input,
                       std::span<double> force) const = 0;

 protected:
  /// Gain value by index, for subclasses that cache indices.
  double gain(int index) const { return gains_.value(index); }

 private:
  std::string type_;
  GainVector gains_;
  FeedDrive nominal_;
  double sample_time_;
};

using ControllerPtr = std::shared_ptr<const Controller>;

}  // namespace feedtune
