#include "sim/simulator.h"

#include "plant/feed_drive_plant.h"
#include "trajectory/sampled_trajectory.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <typeinfo>

namespace feedtune {

const char* to_string(RunStatus status) {
  switch (status) {
    case RunStatus::kCompleted: return "completed";
    case RunStatus::kDiverged: return "diverged";
    case RunStatus::kOutOfBounds: return "out_of_bounds";
  }
  return "unknown";
}

namespace {

double run_duration(const SimulationOptions& o, const Trajectory& traj) {
  return o.duration_s > 0.0 ? o.duration_s : traj.duration();
}

}  // namespace

RunFootprint run_footprint(const SimulationOptions& o, const Trajectory& trajectory, int axes,
                           int controller_signals, int plant_states) {
  RunFootprint f;
  f.samples = std::round(run_duration(o, trajectory) / o.sample_time_s);
  // MetricsRecorder: the signed e and the applied force per axis and the sample time at every
  // sample, the contour error too when it is computed, and the ballbar's radial deviation on a
  // circle.
  const int per_sample = 2 * axes + 1 + (o.metrics.contour && axes >= 2 ? 1 : 0) +
                         (trajectory.circle() && axes >= 2 ? 1 : 0);
  f.metrics_bytes = (f.samples + 1.0) * per_sample * kBytesPerValue;
  if (o.log_every > 0) {
    f.log_rows = std::floor(f.samples / o.log_every) + 2.0;
    f.log_columns = 2.0 + axes * (6.0 + controller_signals) + plant_states;
  }
  return f;
}

SizeCheck check_run_size(const SimulationOptions& o, const Trajectory& trajectory,
                         const RunFootprint& f) {
  SizeEstimate e;
  e.duration_s = run_duration(o, trajectory);
  e.sample_time_s = o.sample_time_s;
  e.samples = f.samples;
  e.steps = f.samples * o.substeps;
  e.steps_detail = fmt::format("{:.4g} samples x substeps {}", f.samples, o.substeps);
  e.bytes = f.bytes();
  e.log_bytes = f.log_bytes();
  e.memory_limit_bytes = o.memory_limit_bytes;
  e.breakdown =
      fmt::format("metrics {} per sample", human_bytes(f.metrics_bytes / (f.samples + 1.0)));
  if (f.log_rows > 0.0) {
    e.breakdown +=
        fmt::format(", log {:.4g} rows x {:.0f} columns x 8 bytes", f.log_rows, f.log_columns);
  }
  return check_size(e);
}

std::string validate(const SimulationOptions& o, const Plant& truth, const Controller& controller,
                     const Trajectory& trajectory) {
  if (!(o.sample_time_s > 0.0) || !std::isfinite(o.sample_time_s)) {
    return fmt::format("sample time {} s must be > 0", o.sample_time_s);
  }
  if (o.substeps < 1) return fmt::format("substeps {} must be >= 1", o.substeps);
  if (!(o.duration_s >= 0.0)) return fmt::format("duration {} s must be >= 0", o.duration_s);
  if (o.log_every < 0) return fmt::format("log_every {} must be >= 0", o.log_every);
  if (!(o.memory_limit_bytes > 0.0)) {
    return fmt::format("memory limit {} bytes must be > 0", o.memory_limit_bytes);
  }
  const int channels = truth.channels();
  const int signals = static_cast<int>(controller.signal_names().size());
  if (const SizeCheck size = check_run_size(
          o, trajectory,
          run_footprint(o, trajectory, channels, signals,
                        static_cast<int>(truth.state_names().size())));
      !size.ok()) {
    return size.message;
  }
  if (sample_count(run_duration(o, trajectory), o.sample_time_s) < 1)
    return "the run is shorter than one sample";
  if (std::abs(controller.sample_time() - o.sample_time_s) > 1e-15) {
    return fmt::format("controller sample time {} s differs from the simulation's {} s",
                       controller.sample_time(), o.sample_time_s);
  }
  if (const std::string err = truth.validate(o.sample_time_s / o.substeps); !err.empty()) {
    return "true plant: " + err;
  }
  if (controller.nominal().axis_count() != channels) {
    return fmt::format("controller knows {} channels, the {} plant has {}",
                       controller.nominal().axis_count(), truth.model(), channels);
  }
  for (std::size_t a = 0; a < o.command_excitation.size(); ++a) {
    if (!o.command_excitation[a]) continue;
    if (static_cast<int>(a) >= channels) return fmt::format("command excitation on channel {} of {}", a, channels);
    const std::int64_t samples = sample_count(run_duration(o, trajectory), o.sample_time_s);
    if (static_cast<std::int64_t>(o.command_excitation[a]->size()) < samples + 1)
      return fmt::format("command excitation of channel {} has {} samples, the run {}", a,
                         o.command_excitation[a]->size(), samples + 1);
  }
  if (!o.initial_offset_m.empty() && static_cast<int>(o.initial_offset_m.size()) != channels) {
    return fmt::format("initial offset has {} entries for {} channels", o.initial_offset_m.size(),
                       channels);
  }
  if (!(o.actuator.force_limit_n > 0.0)) {
    return fmt::format("force limit {} N must be > 0", o.actuator.force_limit_n);
  }
  if (o.sensor.kind == SensorKind::kObserver && !(o.sensor.observer_bandwidth_hz > 0.0 &&
                                                   2.0 * 3.14159265358979 * o.sensor.observer_bandwidth_hz * o.sample_time_s < 0.5)) {
    return fmt::format("sensor: observer bandwidth {} Hz must be > 0 and below 0.5 / (2 pi Ts) = {:.4g} Hz",
                       o.sensor.observer_bandwidth_hz, 0.5 / (2.0 * 3.14159265358979 * o.sample_time_s));
  }
  if (o.sensor.kind != SensorKind::kIdeal &&
      (!(o.sensor.encoder_resolution_m >= 0.0) || !(o.sensor.noise_std_m >= 0.0) ||
       !(o.sensor.velocity_filter_hz > 0.0) || !(o.sensor.acceleration_filter_hz > 0.0))) {
    return "sensor: resolution and noise must be >= 0, filter cutoffs > 0";
  }
  return {};
}

std::string validate(const SimulationOptions& o, const FeedDrive& truth,
                     const Controller& controller, const Trajectory& trajectory) {
  if (const std::string err = validate(truth); !err.empty()) return "true plant: " + err;
  return validate(o, FeedDrivePlant(truth), controller, trajectory);
}

SimulationSummary simulate(const FeedDrive& truth, const DisturbanceSet& disturbances,
                           const Trajectory& trajectory, const Controller& controller,
                           const SimulationOptions& o) {
  return simulate(FeedDrivePlant(truth), disturbances, trajectory, controller, o);
}

namespace {

/// One closed loop of a lockstep group: everything simulate() keeps across samples, and the
/// loop body cut where the lanes meet (the control law and the plant interval).
class ClosedLoop {
 public:
  explicit ClosedLoop(const LaneRun& run)
      : truth_(*run.truth), disturbances_(*run.disturbances), trajectory_(*run.trajectory),
        controller_(*run.controller), o_(*run.options), axes_(truth_.channels()),
        channels_(static_cast<std::size_t>(axes_)),
        n_(sample_count(run_duration(o_, trajectory_), o_.sample_time_s)),
        ts_(o_.sample_time_s),
        // The end-effector point is needed only when the contour error or the ballbar is
        // recorded.
        records_point_(truth_.planar() && (o_.metrics.contour || trajectory_.circle().has_value())),
        cstate_(controller_.make_state()),
        signal_names_(controller_.signal_names()),
        state_names_(truth_.state_names()),
        recorder_(o_.metrics, trajectory_, axes_, n_ + 1, ts_, signal_names_, truth_.planar()),
        sensor_(o_.sensor, ts_, o_.seed, controller_.nominal()),
        limit_(o_.actuator.force_limit_n) {
    if (const std::optional<PointToPointMove> move = trajectory_.move()) {
      // The step metrics see channels: map the move's end points through the plant.
      std::array<AxisReference, kMaxAxes> from{}, to{};
      PathSample at;
      at.position = move->start;
      truth_.channel_references(at, from.data());
      at.position = move->end;
      truth_.channel_references(at, to.data());
      std::array<double, kMaxAxes> start{}, end{};
      for (std::size_t a = 0; a < channels_; ++a) {
        start[a] = from[a].position;
        end[a] = to[a].position;
      }
      recorder_.set_move(start.data(), end.data());
    }
    // Learning: the offset on each channel's reference, its rate and its acceleration (central
    // differences: the offset is low-pass filtered, so smooth), and the measured positions.
    if (const ReferenceLearning* learning = run.learning) {
      offset_ = learning->offset;
      measured_ = learning->measured;
      for (std::size_t c = 0; c < channels_; ++c) {
        if (offset_[c] && offset_[c]->size() != static_cast<std::size_t>(n_ + 1)) {
          throw std::invalid_argument(fmt::format("learning offset of channel {} has {} samples, the run {}",
                                                  c, offset_[c]->size(), n_ + 1));
        }
        if (measured_[c]) measured_[c]->assign(static_cast<std::size_t>(n_ + 1), 0.0);
      }
    }
    start_log();

    // The machine starts at rest at the reference start (plus the initial offset).
    const PathSample start = trajectory_.evaluate(0.0);
    truth_.channel_references(start, ref_.data());
    std::array<double, kMaxAxes> q0{};
    for (std::size_t a = 0; a < channels_; ++a) {
      q0[a] = ref_[a].position + (o_.initial_offset_m.empty() ? 0.0 : o_.initial_offset_m[a]);
      dist_[a] = disturbances_.evaluate(0.0, static_cast<int>(a), ref_[a]);
    }
    x_ = truth_.rest_state(q0.data());
    // The true acceleration (the plant's forward dynamics at t_k-) reaches a controller only
    // through ideal sensors, and only one that reads it needs it (the gantry's costs a solve).
    true_acceleration_ = o_.sensor.kind == SensorKind::kIdeal && controller_.reads_acceleration();
    stored_start_ = truth_.stored_energy(x_, dist_.data());
    truth_.channel_kinematics(x_, force_.data(), dist_.data(), kinematics_.data(), true_acceleration_);
    std::array<double, kMaxAxes> p0{};
    for (std::size_t a = 0; a < channels_; ++a) p0[a] = kinematics_[a].position;
    sensor_.reset(axes_, p0.data());
  }

  bool running() const { return running_; }

  /// Sample k up to the control law: the reference, what the machine did, the abort bounds
  /// and the sensors. True when the law is to run at this sample; false when the run has
  /// stopped (a bound, divergence, an interrupt, or its last sample, which is logged).
  bool sense(std::int64_t k) {
    k_ = k;
    t_ = sample_instant(k, ts_);
    const bool monitored = o_.monitor.samples_done != nullptr || o_.monitor.cancel != nullptr;
    if (monitored && k % kMonitorStride == 0 && k > 0) {
      if (o_.monitor.samples_done) o_.monitor.samples_done->fetch_add(k - reported_, std::memory_order_relaxed);
      reported_ = k;
      if (o_.monitor.cancel && o_.monitor.cancel->load(std::memory_order_relaxed)) {
        summary_.interrupted = true;
        summary_.reason = fmt::format("interrupted at t = {:.6g} s", t_);
        return stop();
      }
    }
    sample_ = trajectory_.evaluate(t_);
    truth_.channel_references(sample_, ref_.data());
    if (k > 0) {
      truth_.channel_kinematics(x_, applied_.data(), dist_.data(), kinematics_.data(), true_acceleration_);
    }
    bool finite = true;
    for (std::size_t i = 0; i < static_cast<std::size_t>(kMaxPlantStates); ++i) {
      finite = finite && std::isfinite(x_[i]);
    }
    if (!finite) {
      return stop(RunStatus::kDiverged, fmt::format("plant state became non-finite at t = {:.6g} s", t_));
    }
    double worst_error = 0.0;
    int worst_axis = 0;
    std::array<double, kMaxAxes> position{};
    for (std::size_t a = 0; a < channels_; ++a) {
      position[a] = kinematics_[a].position;
      const double e = std::abs(ref_[a].position - position[a]);
      if (e > worst_error) {
        worst_error = e;
        worst_axis = static_cast<int>(a);
      }
    }
    contour_ = recorder_.record_position(t_, sample_, ref_.data(), position.data(),
                                         records_point_ ? truth_.contour_point(x_) : Eigen::Vector2d::Zero());
    if (std::abs(contour_) > o_.abort.max_contour_error_m) {
      return stop(RunStatus::kOutOfBounds,
                  fmt::format("contour error {:.4g} m exceeds the bound {:.4g} m at t = {:.6g} s",
                              std::abs(contour_), o_.abort.max_contour_error_m, t_));
    }
    if (worst_error > o_.abort.max_tracking_error_m) {
      return stop(RunStatus::kOutOfBounds,
                  fmt::format("{} tracking error {:.4g} m exceeds the bound {:.4g} m at t = {:.6g} s",
                              channel_label(worst_axis), worst_error, o_.abort.max_tracking_error_m, t_));
    }

    // The sensors read every sample (the last too, for the log and for learning).
    for (std::size_t a = 0; a < channels_; ++a) {
      meas_[a] = sensor_.measure(static_cast<int>(a), kinematics_[a].position, kinematics_[a].velocity,
                                 kinematics_[a].acceleration);
      if (measured_[a]) (*measured_[a])[static_cast<std::size_t>(k)] = meas_[a].position;
    }
    if (k >= n_) {
      log_sample();
      return stop();
    }
    command_ref_ = ref_;
    for (std::size_t a = 0; a < channels_; ++a) {
      if (!offset_[a]) continue;
      const std::vector<double>& w = *offset_[a];
      const auto kk = static_cast<std::size_t>(k);
      const std::size_t kp = std::min(kk + 1, static_cast<std::size_t>(n_)), km = kk == 0 ? 0 : kk - 1;
      command_ref_[a].position += w[kk];
      command_ref_[a].velocity += (w[kp] - w[km]) / (static_cast<double>(kp - km) * ts_);
      if (kp - km == 2) command_ref_[a].acceleration += (w[kp] - 2.0 * w[kk] + w[km]) / (ts_ * ts_);
    }
    input_ = ControllerInput{t_, std::span<const AxisReference>(command_ref_.data(), channels_),
                             std::span<const AxisMeasurement>(meas_.data(), channels_),
                             std::span<const AxisActuatorFeedback>(feedback_.data(), channels_)};
    input_.force_limit_n = limit_;
    if (k == 0) controller_.initialize(cstate_, input_);
    return true;
  }

  /// This run's lane of the control law.
  ControllerLane control_lane() { return {&controller_, &cstate_, &input_, force_.data()}; }

  /// Sample k after the law: the actuator, its bounds, the log, and the interval's
  /// disturbances and energies. True when the plant is to be advanced over the interval.
  bool actuate() {
    for (std::size_t a = 0; a < channels_; ++a) {
      if (o_.command_excitation[a]) force_[a] += (*o_.command_excitation[a])[static_cast<std::size_t>(k_)];
    }
    bool command_finite = true;
    for (std::size_t a = 0; a < channels_; ++a) {
      command_finite = command_finite && std::isfinite(force_[a]);
      commanded_[a] = o_.actuator.computation_delay ? delayed_[a] : force_[a];
      delayed_[a] = force_[a];
      applied_[a] = std::clamp(commanded_[a], -limit_, limit_);
      feedback_[a] = AxisActuatorFeedback{commanded_[a], applied_[a]};
      sensor_.apply(static_cast<int>(a), applied_[a]);
    }
    if (!command_finite) {
      return stop(RunStatus::kDiverged, fmt::format("controller command became non-finite at t = {:.6g} s", t_));
    }
    recorder_.record_control(applied_.data(), commanded_.data(), cstate_.signals.data());
    std::string saturated;
    for (int i = 0; i < axes_; ++i) {
      const auto a = static_cast<std::size_t>(i);
      if (applied_[a] != commanded_[a]) saturated_time_[a] += ts_;
      if (saturated_time_[a] > o_.abort.max_saturation_time_s) {
        saturated = fmt::format("{} saturated for {:.4g} s, more than the bound {:.4g} s, at t = {:.6g} s",
                                channel_label(i), saturated_time_[a], o_.abort.max_saturation_time_s, t_);
      }
    }
    if (!saturated.empty()) return stop(RunStatus::kOutOfBounds, saturated);
    log_sample();

    // Hold the command over [t, t + Ts]; disturbances at the interval midpoint.
    const double t_mid = interval_midpoint(k_, ts_);
    truth_.channel_references(trajectory_.evaluate(t_mid), mid_ref_.data());
    for (std::size_t a = 0; a < channels_; ++a) {
      dist_[a] = disturbances_.evaluate(t_mid, static_cast<int>(a), mid_ref_[a]);
    }
    // Energy of the force that makes the true plant follow the reference exactly (midpoint
    // rule), and the copper loss of the applied force.
    truth_.ideal_forces(mid_ref_.data(), dist_.data(), ideal_.data());
    const FeedDrive& models = truth_.channel_models();
    for (std::size_t a = 0; a < channels_; ++a) {
      const MotorConstants& motor = models.motors[a];
      const double i_ideal = ideal_[a] / motor.force_constant;
      energy_[a].ideal += (motor.resistance * i_ideal * i_ideal + ideal_[a] * mid_ref_[a].velocity) * ts_;
      const double current = applied_[a] / motor.force_constant;
      energy_[a].copper += motor.resistance * current * current * ts_;
    }
    return true;
  }

  /// This run's lane of the plant interval.
  PlantLane plant_lane() {
    return {&truth_, &x_, applied_.data(), dist_.data(), energy_.data(), &plant_energy_};
  }

  /// The summary once the run has stopped; `wall_time_s` is the run's share of its group's.
  SimulationSummary finish(double wall_time_s) {
    if (o_.monitor.samples_done) {
      o_.monitor.samples_done->fetch_add(std::min(k_ + 1, n_ + 1) - reported_, std::memory_order_relaxed);
    }
    summary_.end_time_s = static_cast<double>(std::min(k_, n_)) * ts_;
    summary_.metrics = recorder_.finish(summary_.end_time_s);
    truth_.channel_kinetic_change(x_, dist_.data(), energy_.data());
    plant_energy_.stored_change = truth_.stored_energy(x_, dist_.data()) - stored_start_;
    for (std::size_t a = 0; a < channels_; ++a) {
      summary_.metrics.axes[a].energy = energy_[a];
      summary_.metrics.axes[a].channel = truth_.channel_name(static_cast<int>(a));
    }
    summary_.metrics.plant_energy = plant_energy_;
    summary_.wall_time_s = wall_time_s;
    return std::move(summary_);
  }

 private:
  bool stop(RunStatus status = RunStatus::kCompleted, std::string reason = {}) {
    if (status != RunStatus::kCompleted) {
      summary_.status = status;
      summary_.reason = std::move(reason);
    }
    running_ = false;
    return false;
  }

  std::string channel_label(int i) const {
    return (truth_.model() == "gantry" ? "carriage " : "axis ") + truth_.channel_name(i);
  }

  void start_log() {
    if (o_.log_every <= 0) return;
    TimeSeries& log = summary_.log;
    log.columns.push_back("t");
    for (int i = 0; i < axes_; ++i) {
      for (const char* c : {"ref_", "pos_", "meas_", "vel_", "force_", "command_"}) {
        log.columns.push_back(std::string(c) + truth_.channel_name(i));
      }
    }
    log.columns.push_back("contour_error");
    for (int i = 0; i < axes_; ++i) {
      for (const std::string& s : signal_names_) log.columns.push_back(s + "_" + truth_.channel_name(i));
    }
    for (const std::string& s : state_names_) log.columns.push_back(s);
    log.values.reserve(static_cast<std::size_t>(n_ / o_.log_every + 2) * log.columns.size());
  }

  void log_sample() {
    if (o_.log_every <= 0 || (k_ % o_.log_every != 0 && k_ != n_)) return;
    std::vector<double>& values = summary_.log.values;
    values.push_back(t_);
    for (std::size_t a = 0; a < channels_; ++a) {
      for (double value : {ref_[a].position, kinematics_[a].position, meas_[a].position,
                           kinematics_[a].velocity, applied_[a], commanded_[a]})
        values.push_back(value);
    }
    values.push_back(contour_);
    const int n_signals = static_cast<int>(signal_names_.size());
    for (int i = 0; i < axes_; ++i) {
      for (int s = 0; s < n_signals; ++s) values.push_back(cstate_.axis_signals(i)[s]);
    }
    truth_.state_values(x_, state_values_.data());
    for (std::size_t s = 0; s < state_names_.size(); ++s) values.push_back(state_values_[s]);
  }

  const Plant& truth_;
  const DisturbanceSet& disturbances_;
  const Trajectory& trajectory_;
  const Controller& controller_;
  const SimulationOptions& o_;
  const int axes_;
  const std::size_t channels_;
  const std::int64_t n_;
  const double ts_;
  const bool records_point_;
  ControllerState cstate_;
  const std::vector<std::string> signal_names_;
  const std::vector<std::string> state_names_;
  MetricsRecorder recorder_;
  SensorState sensor_;
  const double limit_;
  std::array<const std::vector<double>*, kMaxAxes> offset_{};
  std::array<std::vector<double>*, kMaxAxes> measured_{};
  SimulationSummary summary_;

  std::array<double, kMaxAxes> commanded_{}, applied_{}, delayed_{}, force_{}, ideal_{};
  std::array<AxisReference, kMaxAxes> ref_{}, command_ref_{}, mid_ref_{};
  std::array<AxisMeasurement, kMaxAxes> meas_{}, kinematics_{};
  std::array<AxisActuatorFeedback, kMaxAxes> feedback_{};
  std::array<AxisDisturbance, kMaxAxes> dist_{};
  std::array<AxisEnergy, kMaxAxes> energy_{};
  std::array<double, kMaxAxes> saturated_time_{};
  std::array<double, kMaxPlantStates> state_values_{};
  PlantEnergy plant_energy_;
  PlantState x_{};
  bool true_acceleration_ = false;
  double stored_start_ = 0.0;

  bool running_ = true;
  std::int64_t k_ = 0;         // the sample being simulated (where the run stopped, after)
  std::int64_t reported_ = 0;  // samples already added to samples_done
  double t_ = 0.0;
  PathSample sample_;
  double contour_ = 0.0;
  ControllerInput input_;
};

}  // namespace

bool lane_compatible(const LaneRun& a, const LaneRun& b) {
  return typeid(*a.truth) == typeid(*b.truth) && typeid(*a.controller) == typeid(*b.controller) &&
         a.truth->channels() == b.truth->channels() &&
         a.options->sample_time_s == b.options->sample_time_s &&
         a.options->substeps == b.options->substeps;
}

std::vector<SimulationSummary> simulate_lanes(std::span<const LaneRun> runs) {
  if (runs.empty() || runs.size() > kMaxLanes) {
    throw std::invalid_argument(fmt::format("{} runs in one lockstep group: 1 to {}", runs.size(), kMaxLanes));
  }
  for (const LaneRun& run : runs) {
    if (const std::string err = validate(*run.options, *run.truth, *run.controller, *run.trajectory);
        !err.empty()) {
      throw std::invalid_argument(err);
    }
    if (!lane_compatible(runs.front(), run)) {
      throw std::invalid_argument("runs of one lockstep group differ in plant or controller type, "
                                  "channels, sample time or sub-steps");
    }
  }
  const auto wall_start = std::chrono::steady_clock::now();
  std::vector<std::unique_ptr<ClosedLoop>> loops;
  for (const LaneRun& run : runs) loops.push_back(std::make_unique<ClosedLoop>(run));
  const Controller& law = *runs.front().controller;
  const Plant& plant = *runs.front().truth;
  const double ts = runs.front().options->sample_time_s;
  const int substeps = runs.front().options->substeps;

  std::array<ClosedLoop*, kMaxLanes> stepping{};
  std::array<ControllerLane, kMaxLanes> control{};
  std::array<PlantLane, kMaxLanes> motion{};
  for (std::int64_t k = 0;; ++k) {
    std::size_t controlled = 0;
    for (const auto& loop : loops) {
      if (loop->running() && loop->sense(k)) {
        stepping[controlled] = loop.get();
        control[controlled++] = loop->control_lane();
      }
    }
    if (controlled == 0) break;
    law.compute_lanes(std::span<const ControllerLane>(control.data(), controlled));
    std::size_t moving = 0;
    for (std::size_t l = 0; l < controlled; ++l) {
      if (stepping[l]->actuate()) motion[moving++] = stepping[l]->plant_lane();
    }
    if (moving > 0) plant.advance_lanes(std::span<const PlantLane>(motion.data(), moving), ts, substeps);
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  std::vector<SimulationSummary> summaries;
  for (const auto& loop : loops) summaries.push_back(loop->finish(wall / static_cast<double>(runs.size())));
  return summaries;
}

SimulationSummary simulate(const Plant& truth, const DisturbanceSet& disturbances,
                           const Trajectory& trajectory, const Controller& controller,
                           const SimulationOptions& o, const ReferenceLearning* learning) {
  const LaneRun run{&truth, &disturbances, &trajectory, &controller, &o, learning};
  return std::move(simulate_lanes(std::span<const LaneRun>(&run, 1)).front());
}

}  // namespace feedtune
