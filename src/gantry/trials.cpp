#include "gantry/trials.h"

#include "metrics/contour_error.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace feedtune {

std::vector<std::string> gantry_controller_types() { return {"gismc", "modified_adaptive_smc", "smc_learning"}; }

GantryControllerType gantry_controller_type(const std::string& name) {
  if (name == "gismc") return GantryControllerType::kGlobalIterative;
  if (name == "modified_adaptive_smc") return GantryControllerType::kModifiedAdaptive;
  if (name == "smc_learning") return GantryControllerType::kTraditionalLearning;
  throw std::invalid_argument(fmt::format(
      "unknown gantry controller type '{}' (known: gismc, modified_adaptive_smc, smc_learning)", name));
}

const char* to_string(GantryControllerType type) {
  switch (type) {
    case GantryControllerType::kGlobalIterative: return "gismc";
    case GantryControllerType::kModifiedAdaptive: return "modified_adaptive_smc";
    case GantryControllerType::kTraditionalLearning: return "smc_learning";
  }
  return "unknown";
}

bool uses_learning(GantryControllerType type) { return type != GantryControllerType::kModifiedAdaptive; }

std::vector<GainSpec> gantry_gain_specs(GantryControllerType type) {
  std::vector<GainSpec> g = {
      {"lambda", 6.0, 0.1, 1.0e4, GainScale::kLog, "1/s", "sliding surface s = lambda e + e'"},
      {"a", 10.0, 0.01, 1.0e4, GainScale::kLog, "1/(unit/s)", "slope of the sigmoid sigm_a(s) = tanh(a s / 2)"},
      {"gamma_initial", 1.0, 0.0, 10.0, GainScale::kLinear, "V", "Gamma(0), the fixed gain of C3"},
      {"length_unit", 1.0, 1.0, 1.0e6, GainScale::kLog, "1/m", "s is formed in this unit: 1 = m, 1e3 = mm"},
  };
  if (type != GantryControllerType::kTraditionalLearning) {
    g.push_back({"gamma_bar", 1000.0, 0.0, 1.0e7, GainScale::kLinear, "V/unit", "adaptation rate Gamma' = Gamma_bar |s|"});
  }
  if (type == GantryControllerType::kModifiedAdaptive) {
    g.push_back({"epsilon", 0.01, 0.0, 1.0e3, GainScale::kLinear, "unit/s", "band inside which Gamma falls"});
  }
  return g;
}

void zero_phase_lowpass(std::vector<double>& x, double cutoff_hz, double ts) {
  if (x.size() < 3) return;
  const double k = std::tan(std::numbers::pi * cutoff_hz * ts);
  const double norm = 1.0 / (1.0 + std::numbers::sqrt2 * k + k * k);
  const double b0 = k * k * norm, b1 = 2.0 * b0, b2 = b0;
  const double a1 = 2.0 * (k * k - 1.0) * norm, a2 = (1.0 - std::numbers::sqrt2 * k + k * k) * norm;
  const auto pass = [&](auto begin, auto end) {
    // Start as if the signal had been constant at its first value (no start-up step).
    double x1 = *begin, x2 = *begin, y1 = *begin, y2 = *begin;
    for (auto it = begin; it != end; ++it) {
      const double in = *it;
      const double out = b0 * in + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = in;
      y2 = y1;
      y1 = out;
      *it = out;
    }
  };
  pass(x.begin(), x.end());
  pass(x.rbegin(), x.rend());
}

std::vector<double> learning_update(const std::vector<double>& learned, const std::vector<double>& reference,
                                    const std::vector<double>& measured, const LearningOptions& options,
                                    double sample_time_s) {
  const std::size_t size = learned.size();
  if (reference.size() != size || measured.size() != size || size == 0) {
    throw std::invalid_argument("learning_update: signals must have the same, non-zero length");
  }
  const std::size_t n = size - 1;
  std::vector<double> next(size);
  if (options.law == LearningOptions::Law::kStandard) {
    for (std::size_t k = 0; k <= n; ++k) {
      const std::size_t lead = std::min(k + static_cast<std::size_t>(options.lead_samples), n);
      next[k] = learned[k] + options.gain * (reference[lead] - measured[lead]);
    }
    zero_phase_lowpass(next, options.q_cutoff_hz, sample_time_s);
  } else {
    // As printed: the error against the modified reference r + w, no lead, no filter.
    for (std::size_t k = 0; k <= n; ++k) {
      next[k] = learned[k] + options.gain * (reference[k] + learned[k] - measured[k]);
    }
  }
  return next;
}

std::vector<std::string> gantry_log_columns() {
  std::vector<std::string> columns = {"t"};
  for (const char* c : {"x1", "x2", "y"}) {
    for (const char* signal : {"ref_", "pos_", "force_", "command_"}) columns.push_back(std::string(signal) + c);
  }
  for (const char* q : {"q_X", "q_Theta", "q_Y", "qd_X", "qd_Theta", "qd_Y"}) columns.emplace_back(q);
  return columns;
}

namespace {

struct Plant6 {
  Eigen::Vector3d q, qd;
};

double trial_duration(const TrialOptions& o, const Trajectory& path) {
  return o.duration_s > 0.0 ? o.duration_s : path.duration();
}

// Per-sample values of one run: reference, reference rate, learned offset and measured
// position of the three carriages, and learning_update's result while it replaces the offset.
constexpr double kGantryValuesPerSample = 13.0;

}  // namespace

std::string validate(const TrialOptions& o, const Trajectory& path) {
  if (!(o.sample_time_s > 0.0) || o.substeps < 1 || o.trials < 1) {
    return "gantry trials: need sample time > 0, substeps >= 1, trials >= 1";
  }
  if (o.log_every < 0 || o.log_trial < 0 || o.log_trial > o.trials) {
    return fmt::format(
        "gantry trials: log_every {} must be >= 0 and log_trial {} in [0, trials = {}]",
        o.log_every, o.log_trial, o.trials);
  }
  if (!(o.sensor.noise_std_m >= 0.0)) return "gantry trials: encoder noise must be >= 0";
  if (!(o.memory_limit_bytes > 0.0)) {
    return fmt::format("gantry trials: memory limit {} bytes must be > 0", o.memory_limit_bytes);
  }
  if (const SizeCheck size = check_trials_size(o, path, 1, 1); !size.ok())
    return "gantry trials: " + size.message;
  if (sample_count(trial_duration(o, path), o.sample_time_s) < 1)
    return "gantry trials: the run is shorter than one sample";
  return {};
}

SizeCheck check_trials_size(const TrialOptions& o, const Trajectory& path, int controllers,
                            int concurrent) {
  SizeEstimate e;
  e.duration_s = trial_duration(o, path);
  e.sample_time_s = o.sample_time_s;
  e.samples = std::round(e.duration_s / o.sample_time_s);
  e.steps = e.samples * o.substeps * o.trials;
  e.steps_detail =
      fmt::format("{:.4g} samples x substeps {} x trials {}", e.samples, o.substeps, o.trials);
  const double run_bytes = (e.samples + 1.0) * kGantryValuesPerSample * kBytesPerValue;
  const double at_once = std::max(1, std::min(controllers, concurrent));
  double log_values = 0.0;
  if (o.log_every > 0) {
    log_values = (std::floor(e.samples / o.log_every) + 2.0) *
                 static_cast<double>(gantry_log_columns().size());
  }
  const double logs = log_values * kBytesPerValue * controllers;
  const double text = log_values * kLogTextBytesPerValue;
  e.bytes = run_bytes * at_once + logs + text;
  e.log_bytes = logs + text;
  e.memory_limit_bytes = o.memory_limit_bytes;
  e.breakdown =
      fmt::format("{} per controller's run x {:.0f} at once", human_bytes(run_bytes), at_once);
  if (log_values > 0.0) {
    e.breakdown += fmt::format(
        ", logs {} ({} x {:.4g} rows), CSV text {}", human_bytes(logs), controllers,
        log_values / static_cast<double>(gantry_log_columns().size()), human_bytes(text));
  }
  return check_size(e);
}

std::int64_t gantry_run_samples(const TrialOptions& o, const Trajectory& path) {
  return (sample_count(trial_duration(o, path), o.sample_time_s) + 1) * o.trials;
}

GantryRun run_gantry_trials(const GantryParameters& p, const Trajectory& path,
                            const std::string& name, GantryControllerType type,
                            const GainVector& gains, const TrialOptions& o) {
  if (const std::string err = validate(o, path); !err.empty()) throw std::invalid_argument(err);
  const double ts = o.sample_time_s;
  const auto n = static_cast<std::size_t>(sample_count(trial_duration(o, path), ts));
  const double lambda = gains["lambda"], a = gains["a"], gamma0 = gains["gamma_initial"],
               unit = gains["length_unit"];
  const double gamma_bar = type == GantryControllerType::kTraditionalLearning ? 0.0 : gains["gamma_bar"];
  const double epsilon = type == GantryControllerType::kModifiedAdaptive ? gains["epsilon"] : 0.0;
  const double alpha_v = 1.0 - std::exp(-2.0 * std::numbers::pi * o.sensor.velocity_filter_hz * ts);
  const double res = o.sensor.encoder_resolution_m;
  const auto quantise = [&](double x) { return res > 0.0 ? res * std::round(x / res) : x; };
  std::mt19937_64 engine(o.seed);
  std::normal_distribution<double> unit_noise(0.0, 1.0);
  const auto measure = [&](double x) {
    return quantise(o.sensor.noise_std_m > 0.0 ? x + o.sensor.noise_std_m * unit_noise(engine) : x);
  };
  const int log_trial = o.log_trial > 0 ? o.log_trial : o.trials;
  GantryRun run;
  run.controller = name;
  run.type = type;
  if (o.log_every > 0) run.log.columns = gantry_log_columns();

  // Original references of the carriages at the samples: x1 = x2 = x_ref, y = y_ref.
  std::vector<double> ref[3], ref_vel[3], learned[3], measured[3];
  for (int c = 0; c < 3; ++c) {
    ref[c].resize(n + 1);
    ref_vel[c].resize(n + 1);
    learned[c].assign(n + 1, 0.0);
    measured[c].assign(n + 1, 0.0);
  }
  for (std::size_t k = 0; k <= n; ++k) {
    const PathSample s = path.evaluate(static_cast<double>(k) * ts);
    ref[0][k] = ref[1][k] = s.position[0];
    ref_vel[0][k] = ref_vel[1][k] = s.velocity[0];
    ref[2][k] = s.position[1];
    ref_vel[2][k] = s.velocity[1];
  }

  const double h = ts / o.substeps;
  std::atomic<std::int64_t>* const samples_done = o.monitor.samples_done;
  const std::atomic<bool>* const cancel = o.monitor.cancel;
  const bool monitored = samples_done != nullptr || cancel != nullptr;
  constexpr auto stride = static_cast<std::size_t>(kMonitorStride);
  for (int trial = 0; trial < o.trials; ++trial) {
    const bool logging = o.log_every > 0 && trial < log_trial;
    if (logging) {
      run.log.values.clear();
      run.logged_trial = trial + 1;
    }
    Eigen::Vector3d force = Eigen::Vector3d::Zero(), command = Eigen::Vector3d::Zero();
    double y[3] = {};
    const auto log_row = [&](double t, std::size_t k, const Plant6& state) {
      std::vector<double>& v = run.log.values;
      v.push_back(t);
      for (int c = 0; c < 3; ++c) {
        for (const double value : {ref[c][k], y[c], force[c], command[c]}) v.push_back(value);
      }
      for (int i = 0; i < 3; ++i) v.push_back(state.q[i]);
      for (int i = 0; i < 3; ++i) v.push_back(state.qd[i]);
    };
    TrialMetrics m;
    Plant6 x{Eigen::Vector3d(ref[0][0], 0.0, ref[2][0]), Eigen::Vector3d::Zero()};
    double gamma[3] = {gamma0, gamma0, gamma0};
    double last_pos[3], vel_est[3] = {0.0, 0.0, 0.0};
    const Eigen::Vector3d x0 = gantry_carriages<double>(p, x.q);
    for (int c = 0; c < 3; ++c) last_pos[c] = quantise(x0[c]);
    double sum_e2[3] = {}, sum_s2[3] = {}, sum_contour2 = 0.0;
    std::size_t samples = 0;
    std::size_t reported = 0;  // samples of this trial already added to samples_done
    for (std::size_t k = 0; k <= n; ++k) {
      const double t = static_cast<double>(k) * ts;
      if (monitored && k % stride == 0 && k > 0) {
        if (samples_done)
          samples_done->fetch_add(static_cast<std::int64_t>(k - reported),
                                  std::memory_order_relaxed);
        reported = k;
        if (cancel && cancel->load(std::memory_order_relaxed)) {
          run.interrupted = true;
          break;
        }
      }
      if (!x.q.allFinite() || !x.qd.allFinite()) {
        m.finite = false;
        break;
      }
      const Eigen::Vector3d carriages = gantry_carriages<double>(p, x.q);
      for (int c = 0; c < 3; ++c) {
        const double e = carriages[c] - ref[c][k];
        sum_e2[c] += e * e;
        m.max_error_m[c] = std::max(m.max_error_m[c], std::abs(e));
      }
      const Eigen::Vector2d ee = gantry_end_effector<double>(x.q);
      const ContourPoint cp = contour_error(path, ee, std::clamp(t, 0.0, path.duration()));
      sum_contour2 += cp.signed_distance * cp.signed_distance;
      m.max_contour_error_m = std::max(m.max_contour_error_m, std::abs(cp.signed_distance));
      ++samples;
      for (int c = 0; c < 3; ++c) y[c] = measure(carriages[c]);
      if (k == n) {
        if (logging) log_row(t, k, x);
        break;
      }

      // Sensors and control at t_k; the command is held over [t_k, t_k + Ts].
      bool saturated_any = false;
      for (int c = 0; c < 3; ++c) {
        measured[c][k] = y[c];
        vel_est[c] += alpha_v * ((y[c] - last_pos[c]) / ts - vel_est[c]);
        last_pos[c] = y[c];
        // The learned offset's rate by central differences (it is Q-filtered, so smooth).
        const std::size_t kp = std::min(k + 1, n), km = k == 0 ? 0 : k - 1;
        const double learned_rate = (learned[c][kp] - learned[c][km]) / (static_cast<double>(kp - km) * ts);
        const double e = y[c] - (ref[c][k] + learned[c][k]);
        const double de = vel_est[c] - (ref_vel[c][k] + learned_rate);
        const double s = unit * (lambda * e + de);
        sum_s2[c] += s * s;
        m.max_sliding[c] = std::max(m.max_sliding[c], std::abs(s));
        const double u_raw = -gamma[c] * std::tanh(0.5 * a * s);
        const double u = std::clamp(u_raw, -o.actuators.command_limit_v, o.actuators.command_limit_v);
        const double f = std::clamp(o.actuators.force_constant_n_per_v * u, -o.actuators.peak_force_n,
                                    o.actuators.peak_force_n);
        const bool saturated = u != u_raw || f != o.actuators.force_constant_n_per_v * u;
        saturated_any = saturated_any || saturated;
        force[c] = f;
        command[c] = u_raw;
        m.command_energy_v2s += u * u * ts;
        // Adaptation, frozen while saturated (anti-windup); Gamma stays >= 0.
        if (!saturated) {
          const double rate = type == GantryControllerType::kModifiedAdaptive
                                  ? gamma_bar * std::abs(s) * (std::abs(s) > epsilon ? 1.0 : -1.0)
                                  : gamma_bar * std::abs(s);
          gamma[c] = std::max(0.0, gamma[c] + ts * rate);
        }
      }
      if (saturated_any) m.saturation_time_s += ts;
      if (logging && k % static_cast<std::size_t>(o.log_every) == 0) log_row(t, k, x);
      for (int sub = 0; sub < o.substeps; ++sub) {
        const Eigen::Vector3d xd_before = gantry_jacobian<double>(p, x.q) * x.qd;
        gantry_rk4_step<double>(p, x.q, x.qd, force, h);
        const Eigen::Vector3d xd_after = gantry_jacobian<double>(p, x.q) * x.qd;
        m.energy_mechanical_j += 0.5 * h * force.dot(xd_before + xd_after);
      }
    }
    for (int c = 0; c < 3; ++c) {
      m.rms_error_m[c] = std::sqrt(sum_e2[c] / static_cast<double>(std::max<std::size_t>(samples, 1)));
      m.rms_sliding[c] = std::sqrt(sum_s2[c] / static_cast<double>(std::max<std::size_t>(samples, 1)));
      m.final_gamma[c] = gamma[c];
    }
    m.rms_contour_error_m = std::sqrt(sum_contour2 / static_cast<double>(std::max<std::size_t>(samples, 1)));
    if (samples_done)
      samples_done->fetch_add(static_cast<std::int64_t>(samples - reported),
                              std::memory_order_relaxed);
    if (run.interrupted) break;
    run.trials.push_back(m);
    if (!m.finite) break;

    // Learning update for the next trial.
    if (uses_learning(type)) {
      for (int c = 0; c < 3; ++c) {
        measured[c][n] = measured[c][n - 1];
        std::vector<double> next = learning_update(learned[c], ref[c], measured[c], o.learning, ts);
        learned[c] = std::move(next);
      }
    }
  }
  return run;
}

}  // namespace feedtune
