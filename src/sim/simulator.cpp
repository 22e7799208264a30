#include "sim/simulator.h"

#include "plant/feed_drive_plant.h"
#include "trajectory/sampled_trajectory.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>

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

SimulationSummary simulate(const Plant& truth, const DisturbanceSet& disturbances,
                           const Trajectory& trajectory, const Controller& controller,
                           const SimulationOptions& o, const ReferenceLearning* learning) {
  if (const std::string err = validate(o, truth, controller, trajectory); !err.empty()) {
    throw std::invalid_argument(err);
  }
  const auto wall_start = std::chrono::steady_clock::now();
  const int axes = truth.channels();
  const auto channels = static_cast<std::size_t>(axes);
  const std::int64_t n = sample_count(run_duration(o, trajectory), o.sample_time_s);
  const double ts = o.sample_time_s;
  const bool planar = truth.planar();
  // The end-effector point is needed only when the contour error or the ballbar is recorded.
  const bool records_point = planar && (o.metrics.contour || trajectory.circle().has_value());
  const std::string channel_kind = truth.model() == "gantry" ? "carriage " : "axis ";
  const auto channel_label = [&](int i) { return channel_kind + truth.channel_name(i); };

  ControllerState cstate = controller.make_state();
  const std::vector<std::string> signal_names = controller.signal_names();
  const int n_signals = static_cast<int>(signal_names.size());
  const std::vector<std::string> state_names = truth.state_names();
  MetricsRecorder recorder(o.metrics, trajectory, axes, n + 1, ts, signal_names, planar);
  if (const std::optional<PointToPointMove> move = trajectory.move()) {
    // The step metrics see channels: map the move's end points through the plant.
    std::array<AxisReference, kMaxAxes> from{}, to{};
    PathSample at;
    at.position = move->start;
    truth.channel_references(at, from.data());
    at.position = move->end;
    truth.channel_references(at, to.data());
    std::array<double, kMaxAxes> start{}, end{};
    for (std::size_t a = 0; a < channels; ++a) {
      start[a] = from[a].position;
      end[a] = to[a].position;
    }
    recorder.set_move(start.data(), end.data());
  }
  SensorState sensor(o.sensor, ts, o.seed, controller.nominal());

  // Learning: the offset on each channel's reference, its rate and its acceleration (central
  // differences: the offset is low-pass filtered, so smooth), and the measured positions.
  std::array<const std::vector<double>*, kMaxAxes> offset{};
  std::array<std::vector<double>*, kMaxAxes> measured{};
  if (learning) {
    offset = learning->offset;
    measured = learning->measured;
    for (std::size_t c = 0; c < channels; ++c) {
      if (offset[c] && offset[c]->size() != static_cast<std::size_t>(n + 1)) {
        throw std::invalid_argument(fmt::format("learning offset of channel {} has {} samples, the run {}",
                                                c, offset[c]->size(), n + 1));
      }
      if (measured[c]) measured[c]->assign(static_cast<std::size_t>(n + 1), 0.0);
    }
  }

  SimulationSummary summary;
  TimeSeries& log = summary.log;
  if (o.log_every > 0) {
    log.columns.push_back("t");
    for (int i = 0; i < axes; ++i) {
      for (const char* c : {"ref_", "pos_", "meas_", "vel_", "force_", "command_"}) {
        log.columns.push_back(std::string(c) + truth.channel_name(i));
      }
    }
    log.columns.push_back("contour_error");
    for (int i = 0; i < axes; ++i) {
      for (const std::string& s : signal_names) log.columns.push_back(s + "_" + truth.channel_name(i));
    }
    for (const std::string& s : state_names) log.columns.push_back(s);
    log.values.reserve(static_cast<std::size_t>(n / o.log_every + 2) * log.columns.size());
  }

  std::array<double, kMaxAxes> commanded{}, applied{}, delayed{}, force{}, ideal{};
  std::array<AxisReference, kMaxAxes> ref{}, command_ref{}, mid_ref{};
  std::array<AxisMeasurement, kMaxAxes> meas{}, kinematics{};
  std::array<AxisActuatorFeedback, kMaxAxes> feedback{};
  std::array<AxisDisturbance, kMaxAxes> dist{};
  std::array<AxisEnergy, kMaxAxes> energy{};
  std::array<double, kMaxAxes> saturated_time{};
  std::array<double, kMaxPlantStates> state_values{};
  PlantEnergy plant_energy;

  // The machine starts at rest at the reference start (plus the initial offset).
  const PathSample start = trajectory.evaluate(0.0);
  truth.channel_references(start, ref.data());
  std::array<double, kMaxAxes> q0{};
  for (std::size_t a = 0; a < channels; ++a) {
    q0[a] = ref[a].position + (o.initial_offset_m.empty() ? 0.0 : o.initial_offset_m[a]);
    dist[a] = disturbances.evaluate(0.0, static_cast<int>(a), ref[a]);
  }
  PlantState x = truth.rest_state(q0.data());
  // The true acceleration (the plant's forward dynamics at t_k-) reaches a controller only
  // through ideal sensors, and only one that reads it needs it (the gantry's costs a solve).
  const bool true_acceleration =
      o.sensor.kind == SensorKind::kIdeal && controller.reads_acceleration();
  const double stored_start = truth.stored_energy(x, dist.data());
  truth.channel_kinematics(x, force.data(), dist.data(), kinematics.data(), true_acceleration);
  {
    std::array<double, kMaxAxes> p0{};
    for (std::size_t a = 0; a < channels; ++a) p0[a] = kinematics[a].position;
    sensor.reset(axes, p0.data());
  }

  const double limit = o.actuator.force_limit_n;
  std::atomic<std::int64_t>* const samples_done = o.monitor.samples_done;
  const std::atomic<bool>* const cancel = o.monitor.cancel;
  const bool monitored = samples_done != nullptr || cancel != nullptr;
  std::int64_t reported = 0;  // samples already added to samples_done
  std::int64_t k = 0;
  for (; k <= n; ++k) {
    const double t = sample_instant(k, ts);
    if (monitored && k % kMonitorStride == 0 && k > 0) {
      if (samples_done) samples_done->fetch_add(k - reported, std::memory_order_relaxed);
      reported = k;
      if (cancel && cancel->load(std::memory_order_relaxed)) {
        summary.interrupted = true;
        summary.reason = fmt::format("interrupted at t = {:.6g} s", t);
        break;
      }
    }
    const PathSample sample = trajectory.evaluate(t);
    truth.channel_references(sample, ref.data());
    if (k > 0) {
      truth.channel_kinematics(x, applied.data(), dist.data(), kinematics.data(), true_acceleration);
    }
    bool finite = true;
    for (std::size_t i = 0; i < static_cast<std::size_t>(kMaxPlantStates); ++i) {
      finite = finite && std::isfinite(x[i]);
    }
    if (!finite) {
      summary.status = RunStatus::kDiverged;
      summary.reason = fmt::format("plant state became non-finite at t = {:.6g} s", t);
      break;
    }
    double worst_error = 0.0;
    int worst_axis = 0;
    std::array<double, kMaxAxes> position{};
    for (std::size_t a = 0; a < channels; ++a) {
      position[a] = kinematics[a].position;
      const double e = std::abs(ref[a].position - position[a]);
      if (e > worst_error) {
        worst_error = e;
        worst_axis = static_cast<int>(a);
      }
    }
    const double contour =
        recorder.record_position(t, sample, ref.data(), position.data(),
                                 records_point ? truth.contour_point(x) : Eigen::Vector2d::Zero());
    if (std::abs(contour) > o.abort.max_contour_error_m) {
      summary.status = RunStatus::kOutOfBounds;
      summary.reason = fmt::format("contour error {:.4g} m exceeds the bound {:.4g} m at t = {:.6g} s",
                                   std::abs(contour), o.abort.max_contour_error_m, t);
      break;
    }
    if (worst_error > o.abort.max_tracking_error_m) {
      summary.status = RunStatus::kOutOfBounds;
      summary.reason = fmt::format("{} tracking error {:.4g} m exceeds the bound {:.4g} m at t = {:.6g} s",
                                   channel_label(worst_axis), worst_error,
                                   o.abort.max_tracking_error_m, t);
      break;
    }

    // The sensors read every sample (the last too, for the log and for learning).
    for (std::size_t a = 0; a < channels; ++a) {
      meas[a] = sensor.measure(static_cast<int>(a), kinematics[a].position, kinematics[a].velocity,
                               kinematics[a].acceleration);
      if (measured[a]) (*measured[a])[static_cast<std::size_t>(k)] = meas[a].position;
    }
    const bool control_this_sample = k < n;
    if (control_this_sample) {
      command_ref = ref;
      for (std::size_t a = 0; a < channels; ++a) {
        if (!offset[a]) continue;
        const std::vector<double>& w = *offset[a];
        const auto kk = static_cast<std::size_t>(k);
        const std::size_t kp = std::min(kk + 1, static_cast<std::size_t>(n)), km = kk == 0 ? 0 : kk - 1;
        command_ref[a].position += w[kk];
        command_ref[a].velocity += (w[kp] - w[km]) / (static_cast<double>(kp - km) * ts);
        if (kp - km == 2) command_ref[a].acceleration += (w[kp] - 2.0 * w[kk] + w[km]) / (ts * ts);
      }
      ControllerInput input{t, std::span<const AxisReference>(command_ref.data(), channels),
                            std::span<const AxisMeasurement>(meas.data(), channels),
                            std::span<const AxisActuatorFeedback>(feedback.data(), channels)};
      input.force_limit_n = limit;
      if (k == 0) controller.initialize(cstate, input);
      controller.compute(cstate, input, std::span<double>(force.data(), channels));
      for (std::size_t a = 0; a < channels; ++a) {
        if (o.command_excitation[a]) force[a] += (*o.command_excitation[a])[static_cast<std::size_t>(k)];
      }
      bool command_finite = true;
      for (std::size_t a = 0; a < channels; ++a) {
        command_finite = command_finite && std::isfinite(force[a]);
        commanded[a] = o.actuator.computation_delay ? delayed[a] : force[a];
        delayed[a] = force[a];
        applied[a] = std::clamp(commanded[a], -limit, limit);
        feedback[a] = AxisActuatorFeedback{commanded[a], applied[a]};
        sensor.apply(static_cast<int>(a), applied[a]);
      }
      if (!command_finite) {
        summary.status = RunStatus::kDiverged;
        summary.reason = fmt::format("controller command became non-finite at t = {:.6g} s", t);
        break;
      }
      recorder.record_control(applied.data(), commanded.data(), cstate.signals.data());
      for (int i = 0; i < axes; ++i) {
        const auto a = static_cast<std::size_t>(i);
        if (applied[a] != commanded[a]) saturated_time[a] += ts;
        if (saturated_time[a] > o.abort.max_saturation_time_s) {
          summary.status = RunStatus::kOutOfBounds;
          summary.reason = fmt::format("{} saturated for {:.4g} s, more than the bound {:.4g} s, at t = {:.6g} s",
                                       channel_label(i), saturated_time[a], o.abort.max_saturation_time_s, t);
        }
      }
      if (summary.status != RunStatus::kCompleted) break;
    }

    if (o.log_every > 0 && (k % o.log_every == 0 || k == n)) {
      log.values.push_back(t);
      for (std::size_t a = 0; a < channels; ++a) {
        for (double value : {ref[a].position, kinematics[a].position, meas[a].position,
                             kinematics[a].velocity, applied[a], commanded[a]})
          log.values.push_back(value);
      }
      log.values.push_back(contour);
      for (int i = 0; i < axes; ++i) {
        for (int s = 0; s < n_signals; ++s) log.values.push_back(cstate.axis_signals(i)[s]);
      }
      truth.state_values(x, state_values.data());
      for (std::size_t s = 0; s < state_names.size(); ++s) log.values.push_back(state_values[s]);
    }
    if (!control_this_sample) break;

    // Hold the command over [t, t + Ts]; disturbances at the interval midpoint.
    const double t_mid = interval_midpoint(k, ts);
    truth.channel_references(trajectory.evaluate(t_mid), mid_ref.data());
    for (std::size_t a = 0; a < channels; ++a) {
      dist[a] = disturbances.evaluate(t_mid, static_cast<int>(a), mid_ref[a]);
    }
    // Energy of the force that makes the true plant follow the reference exactly (midpoint
    // rule), and the copper loss of the applied force.
    truth.ideal_forces(mid_ref.data(), dist.data(), ideal.data());
    const FeedDrive& models = truth.channel_models();
    for (std::size_t a = 0; a < channels; ++a) {
      const MotorConstants& motor = models.motors[a];
      const double i_ideal = ideal[a] / motor.force_constant;
      energy[a].ideal += (motor.resistance * i_ideal * i_ideal + ideal[a] * mid_ref[a].velocity) * ts;
      const double current = applied[a] / motor.force_constant;
      energy[a].copper += motor.resistance * current * current * ts;
    }
    truth.advance(x, applied.data(), dist.data(), ts, o.substeps, energy.data(), plant_energy);
  }

  if (samples_done)
    samples_done->fetch_add(std::min(k + 1, n + 1) - reported, std::memory_order_relaxed);
  summary.end_time_s = static_cast<double>(std::min(k, n)) * ts;
  summary.metrics = recorder.finish(summary.end_time_s);
  truth.channel_kinetic_change(x, dist.data(), energy.data());
  plant_energy.stored_change = truth.stored_energy(x, dist.data()) - stored_start;
  for (std::size_t a = 0; a < channels; ++a) {
    summary.metrics.axes[a].energy = energy[a];
    summary.metrics.axes[a].channel = truth.channel_name(static_cast<int>(a));
  }
  summary.metrics.plant_energy = plant_energy;
  summary.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return summary;
}

}  // namespace feedtune
