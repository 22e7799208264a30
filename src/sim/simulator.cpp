#include "sim/simulator.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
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

// Axis state augmented with the energy quadratures integrated alongside it. Plain scalars,
// not an Eigen 7-vector: the vector's unaligned fill and aligned reads stalled store-to-load
// forwarding on every RK4 stage (about 50 ns per axis-step, measured by the benchmark).
struct AxisAugmentedState {
  double q, v, mechanical, no_regen, viscous, coulomb, disturbance;
};

// x + h * k, field by field.
AxisAugmentedState advance(const AxisAugmentedState& x, double h, const AxisAugmentedState& k) {
  return {x.q + h * k.q, x.v + h * k.v, x.mechanical + h * k.mechanical, x.no_regen + h * k.no_regen,
          x.viscous + h * k.viscous, x.coulomb + h * k.coulomb, x.disturbance + h * k.disturbance};
}

// RK4's stability interval on the negative real axis is about [-2.785, 0]; stay inside it
// with margin for the smooth friction's stiff slope L / (m v_s) near zero speed.
constexpr double kRk4StiffnessMargin = 2.5;

const char* axis_name(int i) {
  static const char* names[kMaxAxes] = {"x", "y", "z", "w"};
  return names[i];
}

double run_duration(const SimulationOptions& o, const Trajectory& traj) {
  return o.duration_s > 0.0 ? o.duration_s : traj.duration();
}

}  // namespace

RunFootprint run_footprint(const SimulationOptions& o, const Trajectory& trajectory, int axes,
                           int controller_signals) {
  RunFootprint f;
  f.samples = std::round(run_duration(o, trajectory) / o.sample_time_s);
  // MetricsRecorder: |e| per axis and the sample time at every sample, |contour error| too
  // when it is computed.
  const int per_sample = axes + 1 + (o.metrics.contour && axes >= 2 ? 1 : 0);
  f.metrics_bytes = (f.samples + 1.0) * per_sample * kBytesPerValue;
  if (o.log_every > 0) {
    f.log_rows = std::floor(f.samples / o.log_every) + 2.0;
    f.log_columns = 2.0 + axes * (5.0 + controller_signals);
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

std::string validate(const SimulationOptions& o, const FeedDrive& truth,
                     const Controller& controller, const Trajectory& trajectory) {
  if (!(o.sample_time_s > 0.0) || !std::isfinite(o.sample_time_s)) {
    return fmt::format("sample time {} s must be > 0", o.sample_time_s);
  }
  if (o.substeps < 1) return fmt::format("substeps {} must be >= 1", o.substeps);
  if (!(o.duration_s >= 0.0)) return fmt::format("duration {} s must be >= 0", o.duration_s);
  if (o.log_every < 0) return fmt::format("log_every {} must be >= 0", o.log_every);
  if (!(o.memory_limit_bytes > 0.0)) {
    return fmt::format("memory limit {} bytes must be > 0", o.memory_limit_bytes);
  }
  const int signals = static_cast<int>(controller.signal_names().size());
  if (const SizeCheck size =
          check_run_size(o, trajectory, run_footprint(o, trajectory, truth.axis_count(), signals));
      !size.ok()) {
    return size.message;
  }
  if (sample_count(run_duration(o, trajectory), o.sample_time_s) < 1)
    return "the run is shorter than one sample";
  if (std::abs(controller.sample_time() - o.sample_time_s) > 1e-15) {
    return fmt::format("controller sample time {} s differs from the simulation's {} s",
                       controller.sample_time(), o.sample_time_s);
  }
  if (const std::string err = validate(truth); !err.empty()) return "true plant: " + err;
  if (truth.axis_count() > 2) {
    return fmt::format("{} axes: the trajectories are two-dimensional (1 or 2 axes)",
                       truth.axis_count());
  }
  if (controller.nominal().axis_count() != truth.axis_count()) {
    return fmt::format("controller knows {} axes, the plant has {}",
                       controller.nominal().axis_count(), truth.axis_count());
  }
  if (!o.initial_offset_m.empty() &&
      static_cast<int>(o.initial_offset_m.size()) != truth.axis_count()) {
    return fmt::format("initial offset has {} entries for {} axes", o.initial_offset_m.size(),
                       truth.axis_count());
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
  if (truth.friction.shape == FrictionShape::kSmooth) {
    const double h = o.sample_time_s / o.substeps;
    for (int i = 0; i < truth.axis_count(); ++i) {
      const AxisParameters& p = truth.axes[static_cast<std::size_t>(i)];
      const double slope = (p.viscous + p.coulomb / truth.friction.velocity_scale) / p.mass;
      if (slope * h > kRk4StiffnessMargin) {
        return fmt::format(
            "axis {}: smooth Coulomb friction is too stiff for the sub-step {} s (slope {:.3g} "
            "1/s x step = {:.3g} > {}): raise substeps or friction velocity_scale",
            i, h, slope, slope * h, kRk4StiffnessMargin);
      }
    }
  }
  return {};
}

SimulationSummary simulate(const FeedDrive& truth, const DisturbanceSet& disturbances,
                           const Trajectory& trajectory, const Controller& controller,
                           const SimulationOptions& o) {
  if (const std::string err = validate(o, truth, controller, trajectory); !err.empty()) {
    throw std::invalid_argument(err);
  }
  const auto wall_start = std::chrono::steady_clock::now();
  const int axes = truth.axis_count();
  const std::int64_t n = sample_count(run_duration(o, trajectory), o.sample_time_s);
  const double ts = o.sample_time_s;
  const double h = ts / o.substeps;
  const FrictionModel& friction = truth.friction;

  ControllerState cstate = controller.make_state();
  const std::vector<std::string> signal_names = controller.signal_names();
  const int n_signals = static_cast<int>(signal_names.size());
  MetricsRecorder recorder(o.metrics, trajectory, axes, n + 1, ts, signal_names);
  SensorState sensor(o.sensor, ts, o.seed, controller.nominal());

  SimulationSummary summary;
  TimeSeries& log = summary.log;
  if (o.log_every > 0) {
    log.columns.push_back("t");
    for (int i = 0; i < axes; ++i) {
      for (const char* c : {"ref_", "pos_", "vel_", "force_", "command_"}) {
        log.columns.push_back(std::string(c) + axis_name(i));
      }
    }
    log.columns.push_back("contour_error");
    for (int i = 0; i < axes; ++i) {
      for (const std::string& s : signal_names) log.columns.push_back(s + "_" + axis_name(i));
    }
    log.values.reserve(static_cast<std::size_t>(n / o.log_every + 2) * log.columns.size());
  }

  std::array<double, kMaxAxes> q{}, v{}, a_true{}, commanded{}, applied{}, delayed{}, force{};
  std::array<AxisReference, kMaxAxes> ref{};
  std::array<AxisMeasurement, kMaxAxes> meas{};
  std::array<AxisActuatorFeedback, kMaxAxes> feedback{};
  std::array<AxisDisturbance, kMaxAxes> dist{};
  std::array<AxisEnergy, kMaxAxes> energy{};
  std::array<double, kMaxAxes> v_initial{};
  std::array<double, kMaxAxes> saturated_time{};

  const PathSample start = trajectory.evaluate(0.0);
  for (int i = 0; i < axes; ++i) {
    const auto a = static_cast<std::size_t>(i);
    q[a] = start.position[i] + (o.initial_offset_m.empty() ? 0.0 : o.initial_offset_m[a]);
    v[a] = 0.0;  // the machine starts at rest
    const AxisReference r0{start.position[i], start.velocity[i], start.acceleration[i], start.jerk[i]};
    dist[a] = disturbances.evaluate(0.0, i, r0);
    a_true[a] = axis_acceleration(truth.axes[a], friction, dist[a], q[a], v[a], 0.0);
  }
  sensor.reset(axes, q.data());

  const double limit = o.actuator.force_limit_n;
  std::atomic<std::int64_t>* const samples_done = o.monitor.samples_done;
  const std::atomic<bool>* const cancel = o.monitor.cancel;
  const bool monitored = samples_done != nullptr || cancel != nullptr;
  std::int64_t reported = 0;  // samples already added to samples_done
  std::int64_t k = 0;
  for (; k <= n; ++k) {
    const double t = static_cast<double>(k) * ts;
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
    for (int i = 0; i < axes; ++i) {
      ref[static_cast<std::size_t>(i)] = AxisReference{sample.position[i], sample.velocity[i],
                                                       sample.acceleration[i], sample.jerk[i]};
    }
    bool finite = true;
    double worst_error = 0.0;
    int worst_axis = 0;
    for (int i = 0; i < axes; ++i) {
      const auto a = static_cast<std::size_t>(i);
      finite = finite && std::isfinite(q[a]) && std::isfinite(v[a]);
      const double e = std::abs(ref[a].position - q[a]);
      if (e > worst_error) {
        worst_error = e;
        worst_axis = i;
      }
    }
    if (!finite) {
      summary.status = RunStatus::kDiverged;
      summary.reason = fmt::format("plant state became non-finite at t = {:.6g} s", t);
      break;
    }
    const double contour = recorder.record_position(t, sample, q.data());
    if (std::abs(contour) > o.abort.max_contour_error_m) {
      summary.status = RunStatus::kOutOfBounds;
      summary.reason = fmt::format("contour error {:.4g} m exceeds the bound {:.4g} m at t = {:.6g} s",
                                   std::abs(contour), o.abort.max_contour_error_m, t);
      break;
    }
    if (worst_error > o.abort.max_tracking_error_m) {
      summary.status = RunStatus::kOutOfBounds;
      summary.reason = fmt::format("axis {} tracking error {:.4g} m exceeds the bound {:.4g} m at t = {:.6g} s",
                                   axis_name(worst_axis), worst_error, o.abort.max_tracking_error_m, t);
      break;
    }

    const bool control_this_sample = k < n;
    if (control_this_sample) {
      for (int i = 0; i < axes; ++i) {
        const auto a = static_cast<std::size_t>(i);
        meas[a] = sensor.measure(i, q[a], v[a], a_true[a]);
      }
      const ControllerInput input{t, std::span<const AxisReference>(ref.data(), static_cast<std::size_t>(axes)),
                                  std::span<const AxisMeasurement>(meas.data(), static_cast<std::size_t>(axes)),
                                  std::span<const AxisActuatorFeedback>(feedback.data(), static_cast<std::size_t>(axes))};
      if (k == 0) controller.initialize(cstate, input);
      controller.compute(cstate, input, std::span<double>(force.data(), static_cast<std::size_t>(axes)));
      bool command_finite = true;
      for (int i = 0; i < axes; ++i) {
        const auto a = static_cast<std::size_t>(i);
        command_finite = command_finite && std::isfinite(force[a]);
        commanded[a] = o.actuator.computation_delay ? delayed[a] : force[a];
        delayed[a] = force[a];
        applied[a] = std::clamp(commanded[a], -limit, limit);
        feedback[a] = AxisActuatorFeedback{commanded[a], applied[a]};
        sensor.apply(i, applied[a]);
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
          summary.reason = fmt::format("axis {} saturated for {:.4g} s, more than the bound {:.4g} s, at t = {:.6g} s",
                                       axis_name(i), saturated_time[a], o.abort.max_saturation_time_s, t);
        }
      }
      if (summary.status != RunStatus::kCompleted) break;
    }

    if (o.log_every > 0 && (k % o.log_every == 0 || k == n)) {
      log.values.push_back(t);
      for (int i = 0; i < axes; ++i) {
        const auto a = static_cast<std::size_t>(i);
        for (double x : {ref[a].position, q[a], v[a], applied[a], commanded[a]}) log.values.push_back(x);
      }
      log.values.push_back(contour);
      for (int i = 0; i < axes; ++i) {
        for (int s = 0; s < n_signals; ++s) log.values.push_back(cstate.axis_signals(i)[s]);
      }
    }
    if (!control_this_sample) break;

    // Hold the command over [t, t + Ts]; disturbances at the interval midpoint.
    const double t_mid = t + 0.5 * ts;
    const PathSample mid = trajectory.evaluate(t_mid);
    for (int i = 0; i < axes; ++i) {
      const auto a = static_cast<std::size_t>(i);
      const AxisParameters& p = truth.axes[a];
      const MotorConstants& motor = truth.motors[a];
      const AxisReference rm{mid.position[i], mid.velocity[i], mid.acceleration[i], mid.jerk[i]};
      const AxisDisturbance d = disturbances.evaluate(t_mid, i, rm);
      dist[a] = d;
      // Force that makes the true plant follow the reference exactly (midpoint rule).
      const double tau_ideal = p.mass * rm.acceleration + friction_force(p, friction, rm.velocity) +
                               d.exogenous + d.k_q * rm.position + d.k_v * rm.velocity +
                               d.k_a * rm.acceleration;
      const double i_ideal = tau_ideal / motor.force_constant;
      energy[a].ideal += (motor.resistance * i_ideal * i_ideal + tau_ideal * rm.velocity) * ts;
      const double current = applied[a] / motor.force_constant;
      energy[a].copper += motor.resistance * current * current * ts;

      const double tau = applied[a];
      // Stage rate; the friction shape is evaluated once and shared by the acceleration and
      // the Coulomb power (tanh is the costliest operation of the loop).
      const auto rate = [&](const AxisAugmentedState& x) {
        const double f = friction_shape(friction, x.v);
        const double coulomb = p.coulomb * f;
        const double acc = (tau - (p.viscous * x.v + coulomb) - d.exogenous - d.k_q * x.q - d.k_v * x.v) /
                           (p.mass + d.k_a);
        const double power = tau * x.v;
        return AxisAugmentedState{x.v, acc, power, std::max(power, 0.0), p.viscous * x.v * x.v, coulomb * x.v,
                                  (d.exogenous + d.k_q * x.q + d.k_v * x.v + d.k_a * acc) * x.v};
      };
      AxisAugmentedState x{q[a], v[a], 0.0, 0.0, 0.0, 0.0, 0.0};
      for (int s = 0; s < o.substeps; ++s) {
        const AxisAugmentedState k1 = rate(x);
        const AxisAugmentedState k2 = rate(advance(x, 0.5 * h, k1));
        const AxisAugmentedState k3 = rate(advance(x, 0.5 * h, k2));
        const AxisAugmentedState k4 = rate(advance(x, h, k3));
        const AxisAugmentedState sum{k1.q + 2.0 * k2.q + 2.0 * k3.q + k4.q,
                                     k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v,
                                     k1.mechanical + 2.0 * k2.mechanical + 2.0 * k3.mechanical + k4.mechanical,
                                     k1.no_regen + 2.0 * k2.no_regen + 2.0 * k3.no_regen + k4.no_regen,
                                     k1.viscous + 2.0 * k2.viscous + 2.0 * k3.viscous + k4.viscous,
                                     k1.coulomb + 2.0 * k2.coulomb + 2.0 * k3.coulomb + k4.coulomb,
                                     k1.disturbance + 2.0 * k2.disturbance + 2.0 * k3.disturbance + k4.disturbance};
        x = advance(x, h / 6.0, sum);
      }
      q[a] = x.q;
      v[a] = x.v;
      energy[a].mechanical += x.mechanical;
      energy[a].no_regen_mechanical += x.no_regen;
      energy[a].viscous += x.viscous;
      energy[a].coulomb += x.coulomb;
      energy[a].disturbance += x.disturbance;
      a_true[a] = axis_acceleration(p, friction, d, q[a], v[a], tau);
    }
  }

  if (samples_done)
    samples_done->fetch_add(std::min(k + 1, n + 1) - reported, std::memory_order_relaxed);
  summary.end_time_s = static_cast<double>(std::min(k, n)) * ts;
  summary.metrics = recorder.finish(summary.end_time_s);
  for (int i = 0; i < axes; ++i) {
    const auto a = static_cast<std::size_t>(i);
    const double effective_mass = truth.axes[a].mass + dist[a].k_a;
    energy[a].kinetic_change = 0.5 * effective_mass * (v[a] * v[a] - v_initial[a] * v_initial[a]);
    summary.metrics.axes[a].energy = energy[a];
  }
  summary.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return summary;
}

}  // namespace feedtune
