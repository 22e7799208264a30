#include "analysis/frequency_response.h"

#include "plant/feed_drive_plant.h"

#include <Eigen/Eigenvalues>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <set>
#include <stdexcept>

namespace feedtune {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = 180.0 / kPi;

// Phase of each point [deg], unwrapped along the frequency axis.
std::vector<double> unwrapped_phase_deg(const std::vector<Complex>& values) {
  std::vector<double> phase(values.size());
  double offset = 0.0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double p = std::arg(values[i]) * kDeg;
    if (i > 0) {
      const double previous = phase[i - 1] - offset;
      if (p - previous > 180.0) offset -= 360.0;
      if (p - previous < -180.0) offset += 360.0;
    }
    phase[i] = p + offset;
  }
  return phase;
}

// The point at fraction s between frequencies a and b, in log frequency.
double log_between(double a, double b, double s) {
  return std::exp(std::log(a) + s * (std::log(b) - std::log(a)));
}

}  // namespace

LoopMargins loop_margins(const LoopResponse& r) {
  LoopMargins m;
  const std::vector<double>& f = r.frequency_hz;
  const std::vector<Complex>& l = r.open_loop;
  if (f.size() != l.size() || f.empty()) return m;
  const std::vector<double> phase = unwrapped_phase_deg(l);
  std::vector<double> gain_db(l.size());
  for (std::size_t i = 0; i < l.size(); ++i) gain_db[i] = 20.0 * std::log10(std::abs(l[i]));
  for (std::size_t i = 0; i + 1 < l.size(); ++i) {
    // |L| = 1 crossings: phase margins.
    if ((gain_db[i] > 0.0) != (gain_db[i + 1] > 0.0)) {
      const double s = gain_db[i] / (gain_db[i] - gain_db[i + 1]);
      double pm = 180.0 + phase[i] + s * (phase[i + 1] - phase[i]);
      pm = std::remainder(pm, 360.0);  // into [-180, 180]
      if (pm < m.phase_margin_deg) {
        m.phase_margin_deg = pm;
        m.gain_crossover_hz = log_between(f[i], f[i + 1], s);
      }
    }
    // Phase crossings of -180 + 360 k: gain margins.
    const double a = std::floor((phase[i] + 180.0) / 360.0),
                 b = std::floor((phase[i + 1] + 180.0) / 360.0);
    if (a != b) {
      const double level = 360.0 * std::max(a, b) - 180.0;
      const double s = (level - phase[i]) / (phase[i + 1] - phase[i]);
      const double gm = -(gain_db[i] + s * (gain_db[i + 1] - gain_db[i]));
      if (gm >= 0.0 && gm < m.gain_margin_db) {
        m.gain_margin_db = gm;
        m.phase_crossover_hz = log_between(f[i], f[i + 1], s);
      } else if (gm < 0.0 && -gm < m.gain_reduction_margin_db) {
        m.gain_reduction_margin_db = -gm;
        m.reduction_crossover_hz = log_between(f[i], f[i + 1], s);
      }
    }
  }
  for (std::size_t i = 0; i < l.size(); ++i) {
    const double d = std::abs(1.0 + l[i]);
    if (!(d >= m.modulus_margin)) {
      m.modulus_margin = d;
      m.modulus_frequency_hz = f[i];
    }
  }
  const std::vector<Complex>& t = r.complementary;
  const double band = 20.0 * std::log10(1.0 / std::sqrt(2.0));
  for (std::size_t i = 1; i < t.size() && i < f.size(); ++i) {
    const double a = 20.0 * std::log10(std::abs(t[i - 1])), b = 20.0 * std::log10(std::abs(t[i]));
    if (a >= band && b < band) {
      m.bandwidth_hz = log_between(f[i - 1], f[i], (a - band) / (a - b));
      break;
    }
  }
  return m;
}

LoopResponse response_from_open_loop(std::vector<double> frequency_hz,
                                     std::vector<Complex> open_loop,
                                     const std::vector<Complex>& plant) {
  LoopResponse r;
  r.frequency_hz = std::move(frequency_hz);
  r.open_loop = std::move(open_loop);
  for (std::size_t i = 0; i < r.open_loop.size(); ++i) {
    const Complex s = 1.0 / (1.0 + r.open_loop[i]);
    r.sensitivity.push_back(s);
    r.complementary.push_back(r.open_loop[i] * s);
    if (i < plant.size()) r.process_sensitivity.push_back(plant[i] * s);
  }
  return r;
}

namespace {

// One channel's PD/PID loop on the linearised feed-drive axis, in discrete time (module comment).
struct LinearLoop {
  double ts = 0.0;
  double ad01 = 0.0, ad11 = 0.0, bd0 = 0.0,
         bd1 = 0.0;  // Ad = [[1, ad01], [0, ad11]], Bd = [bd0, bd1]
  double kp = 0.0, kd = 0.0, ki = 0.0;
  double alpha = 0.0;  // the encoder's velocity low-pass: vf += alpha (dq / ts - vf)
  bool ideal_sensor = true;
  int delay = 0;  // samples between the computed and the applied force (0 or 1)
  // The model feedforward's nominal mass and linearised friction: m^ a_ref + c^ v_ref.
  double nominal_mass = 0.0, nominal_damping = 0.0;

  // L(z), and the plant's position per applied command force P(z) z^-delay into `plant`.
  Complex open_loop(Complex z, Complex* plant = nullptr) const {
    const Complex zi = 1.0 / z;
    // (zI - Ad)^-1 Bd for the upper-triangular Ad.
    const Complex v = bd1 / (z - ad11);
    const Complex q = (bd0 + ad01 * v) / (z - 1.0);
    const Complex velocity =
        ideal_sensor ? v : q * (alpha * (1.0 - zi) / ts) / (1.0 - (1.0 - alpha) * zi);
    const Complex integral = ts / (1.0 - zi);
    const Complex zd = std::pow(zi, delay);
    if (plant) *plant = zd * q;
    return zd * ((kp + ki * integral) * q + kd * velocity);
  }

  // G(z): the measured position per reference offset w, through the feedforward (which sees
  // w's central-difference rate and acceleration, as the learning trials give them) and the
  // feedback (w's position and rate against the measurement): G = z^-d P (kp + ki I +
  // (kd + c^) D1 + m^ D2) / (1 + L).
  Complex offset_to_position(Complex z) const {
    Complex plant = 0.0;
    const Complex l = open_loop(z, &plant);
    const Complex zi = 1.0 / z;
    const Complex d1 = (z - zi) / (2.0 * ts), d2 = (z - 2.0 + zi) / (ts * ts);
    const Complex integral = ts / (1.0 - zi);
    return plant * (kp + ki * integral + (kd + nominal_damping) * d1 + nominal_mass * d2) /
           (1.0 + l);
  }

  // The regulator's state map over one sample (reference zero), states
  // [q_k, v_k, q_{k-1}, vf_{k-1}, I_{k-1}, u_{k-1}]: the same loop as open_loop, so its
  // eigenvalues are the closed-loop poles (the integral state is held at 0 without ki, and the
  // sensor's states are inert with the ideal sensor: neither adds a pole on the unit circle).
  Eigen::Matrix<double, 6, 6> closed_loop_map() const {
    const auto step = [&](const Eigen::Matrix<double, 6, 1>& s) {
      const double q = s[0], v = s[1], q_prev = s[2], vf_prev = s[3], i_prev = s[4], u_prev = s[5];
      const double vf = ideal_sensor ? 0.0 : (1.0 - alpha) * vf_prev + alpha * (q - q_prev) / ts;
      const double velocity = ideal_sensor ? v : vf;
      const double integral = ki != 0.0 ? i_prev + ts * q : 0.0;
      const double u = -(kp * q + ki * integral + kd * velocity);
      const double w = delay == 1 ? u_prev : u;
      Eigen::Matrix<double, 6, 1> next;
      next << q + ad01 * v + bd0 * w, ad11 * v + bd1 * w, q, vf, integral, u;
      return next;
    };
    Eigen::Matrix<double, 6, 6> a;
    for (int c = 0; c < 6; ++c) a.col(c) = step(Eigen::Matrix<double, 6, 1>::Unit(c));
    return a;
  }
};

// The channel's linear loop, or the reason there is none.
std::optional<LinearLoop> linear_loop(const Scenario& scenario, const Controller& controller,
                                      int channel, double velocity_m_s, std::string& reason) {
  const auto* plant = dynamic_cast<const FeedDrivePlant*>(scenario.truth.get());
  if (!plant) {
    reason = fmt::format("the analytic response is for the feed drive; this plant is the {}",
                         scenario.truth->model());
    return std::nullopt;
  }
  if (controller.type() != "pd" && controller.type() != "pid") {
    reason = fmt::format("the analytic response is for the linear controllers pd and pid, not {}",
                         controller.type());
    return std::nullopt;
  }
  const SensorModel& sensor = scenario.options.sensor;
  if (sensor.kind == SensorKind::kObserver) {
    reason = "the observer sensor is not modelled analytically (the measured response covers it)";
    return std::nullopt;
  }
  const FeedDrive& drive = plant->drive();
  const AxisParameters& p = drive.axes.at(static_cast<std::size_t>(channel));
  if (drive.friction.shape == FrictionShape::kSign && velocity_m_s == 0.0) {
    reason = "sign-shaped Coulomb friction has no linearisation at rest";
    return std::nullopt;
  }
  // Friction linearised at the operating velocity: c + L f'(v0) (sign-shaped: flat off zero).
  const auto damping = [&](const AxisParameters& axis, const FrictionModel& friction) {
    if (friction.shape != FrictionShape::kSmooth) return axis.viscous;
    const double th = std::tanh(velocity_m_s / friction.velocity_scale);
    return axis.viscous + axis.coulomb * (1.0 - th * th) / friction.velocity_scale;
  };
  LinearLoop loop;
  const double c = damping(p, drive.friction), m = p.mass;
  const FeedDrive& nominal = controller.nominal();
  const AxisParameters& n = nominal.axes.at(static_cast<std::size_t>(channel));
  loop.nominal_mass = n.mass;
  loop.nominal_damping = damping(n, nominal.friction);
  loop.ts = scenario.options.sample_time_s;
  // Exact zero-order-hold discretisation of q'' = (w - c q') / m (a = c / m > 0).
  const double a = c / m, ea = std::exp(-a * loop.ts), g = (1.0 - ea) / a;
  loop.ad01 = g;
  loop.ad11 = ea;
  loop.bd0 = (loop.ts - g) / (a * m);
  loop.bd1 = g / m;
  const GainVector& gains = controller.gains();
  loop.kp = gains.value(gains.index("kp"));
  loop.kd = gains.value(gains.index("kd"));
  loop.ki = controller.type() == "pid" ? gains.value(gains.index("ki")) : 0.0;
  loop.alpha = 1.0 - std::exp(-2.0 * kPi * sensor.velocity_filter_hz * loop.ts);
  loop.ideal_sensor = sensor.kind == SensorKind::kIdeal;
  loop.delay = scenario.options.actuator.computation_delay ? 1 : 0;
  return loop;
}

double spectral_radius(const LinearLoop& loop) {
  return Eigen::EigenSolver<Eigen::Matrix<double, 6, 6>>(loop.closed_loop_map(), false)
      .eigenvalues()
      .cwiseAbs()
      .maxCoeff();
}

}  // namespace

AnalyticResponse analytic_response(const Scenario& scenario, const Controller& controller,
                                   int channel, double velocity_m_s,
                                   const std::vector<double>& frequency_hz) {
  AnalyticResponse out;
  const std::optional<LinearLoop> loop =
      linear_loop(scenario, controller, channel, velocity_m_s, out.reason);
  if (!loop) return out;
  std::vector<Complex> open_loop, plant_response;
  for (const double f : frequency_hz) {
    Complex plant = 0.0;
    open_loop.push_back(loop->open_loop(std::polar(1.0, 2.0 * kPi * f * loop->ts), &plant));
    plant_response.push_back(plant);
  }
  out.available = true;
  out.spectral_radius = spectral_radius(*loop);
  out.closed_loop_stable = out.spectral_radius < 1.0;
  out.response = response_from_open_loop(frequency_hz, std::move(open_loop), plant_response);
  return out;
}

Complex analytic_open_loop_at(const Scenario& scenario, const Controller& controller, int channel,
                              double velocity_m_s, Complex z) {
  std::string reason;
  const std::optional<LinearLoop> loop =
      linear_loop(scenario, controller, channel, velocity_m_s, reason);
  if (!loop) throw std::invalid_argument(reason);
  return loop->open_loop(z);
}

std::vector<Complex> analytic_closed_loop_poles(const Scenario& scenario,
                                                const Controller& controller, int channel,
                                                double velocity_m_s) {
  std::string reason;
  const std::optional<LinearLoop> loop =
      linear_loop(scenario, controller, channel, velocity_m_s, reason);
  if (!loop) throw std::invalid_argument(reason);
  const auto poles =
      Eigen::EigenSolver<Eigen::Matrix<double, 6, 6>>(loop->closed_loop_map(), false).eigenvalues();
  return {poles.data(), poles.data() + poles.size()};
}

SensitivityPeak sensitivity_peak(const Scenario& scenario, const Controller& controller,
                                 int channel, double velocity_m_s) {
  SensitivityPeak out;
  const std::optional<LinearLoop> loop =
      linear_loop(scenario, controller, channel, velocity_m_s, out.reason);
  if (!loop) return out;
  out.available = true;
  out.closed_loop_stable = spectral_radius(*loop) < 1.0;
  if (!out.closed_loop_stable) {
    out.reason = "the linearised closed loop is unstable (a pole outside the unit circle)";
    out.peak_db = std::numeric_limits<double>::infinity();
    return out;
  }
  // |S| on a log grid from 1 mHz to Nyquist, then the best point's bracket by golden section:
  // |S| is smooth in log frequency, so the peak is found to far below a grid step.
  const double nyquist = 0.5 / loop->ts;
  const auto magnitude = [&](double log_f) {
    return std::abs(
        1.0 / (1.0 + loop->open_loop(std::polar(1.0, 2.0 * kPi * std::exp(log_f) * loop->ts))));
  };
  constexpr int kGrid = 600;
  const double lo = std::log(1e-3), hi = std::log(nyquist);
  int best = 0;
  double best_value = -1.0;
  for (int i = 0; i <= kGrid; ++i) {
    const double v = magnitude(lo + (hi - lo) * i / kGrid);
    if (v > best_value) {
      best_value = v;
      best = i;
    }
  }
  double a = lo + (hi - lo) * std::max(best - 1, 0) / kGrid,
         b = lo + (hi - lo) * std::min(best + 1, kGrid) / kGrid;
  const double r = (std::sqrt(5.0) - 1.0) / 2.0;
  double c = b - r * (b - a), d = a + r * (b - a);
  double fc = magnitude(c), fd = magnitude(d);
  for (int i = 0; i < 60 && b - a > 1e-12; ++i) {
    if (fc > fd) {  // the peak is in [a, d]
      b = d;
      d = c;
      fd = fc;
      c = b - r * (b - a);
      fc = magnitude(c);
    } else {  // in [c, b]
      a = c;
      c = d;
      fc = fd;
      d = a + r * (b - a);
      fd = magnitude(d);
    }
  }
  const double top = std::max({best_value, fc, fd});
  out.peak_db = 20.0 * std::log10(top);
  out.frequency_hz =
      std::exp(top == best_value ? lo + (hi - lo) * best / kGrid : (fc > fd ? c : d));
  return out;
}

LearningResponse learning_response(const Scenario& scenario, const ScenarioController& controller,
                                   int channel, double velocity_m_s,
                                   const std::vector<double>& frequency_hz) {
  LearningResponse out;
  if (scenario.trials.trials < 2 || !controller.learning) {
    out.reason = "the controller does not learn over trials (trials < 2 or \"learning\": false)";
    return out;
  }
  const LearningOptions& law = scenario.trials.learning;
  if (law.law != LearningOptions::Law::kStandard) {
    out.reason =
        "only the standard learning law is analysed (as_published diverges by construction)";
    return out;
  }
  const std::optional<LinearLoop> loop =
      linear_loop(scenario, *controller.controller, channel, velocity_m_s, out.reason);
  if (!loop) return out;
  out.available = true;
  // The Q filter run forward and backward: |H|^2 of the bilinear, pre-warped Butterworth.
  const double warped_cutoff = std::tan(kPi * law.q_cutoff_hz * loop->ts);
  out.max_factor = 0.0;
  for (const double f : frequency_hz) {
    const Complex z = std::polar(1.0, 2.0 * kPi * f * loop->ts);
    const double q = 1.0 / (1.0 + std::pow(std::tan(kPi * f * loop->ts) / warped_cutoff, 4.0));
    const Complex lead = std::pow(z, law.lead_samples);
    const Complex factor = q * (1.0 - law.gain * lead * loop->offset_to_position(z));
    out.frequency_hz.push_back(f);
    out.factor.push_back(factor);
    out.residual.push_back(1.0 - q);
    if (std::abs(factor) > out.max_factor) {
      out.max_factor = std::abs(factor);
      out.max_factor_hz = f;
    }
  }
  out.monotonic = out.max_factor < 1.0;
  return out;
}

void add_loop_figures(const Scenario& scenario, const ScenarioController& controller,
                      ScenarioRun& run) {
  const double velocity = ExcitationOptions{}.velocity_m_s;
  const auto write = [](const SensitivityPeak& peak, AxisMetrics& axis) {
    axis.has_loop = true;
    axis.closed_loop_stable = peak.closed_loop_stable;
    axis.sensitivity_peak_db = peak.peak_db;
    axis.sensitivity_peak_hz = peak.frequency_hz;
  };
  const int channels = scenario.truth->channels();
  for (int c = 0; c < channels; ++c) {
    const SensitivityPeak peak = sensitivity_peak(scenario, *controller.controller, c, velocity);
    if (!peak.available) return;
    const auto k = static_cast<std::size_t>(c);
    if (k < run.summary.metrics.axes.size()) write(peak, run.summary.metrics.axes[k]);
    for (SimulationSummary& trial : run.trials) {
      if (k < trial.metrics.axes.size()) write(peak, trial.metrics.axes[k]);
    }
  }
}

std::vector<int> excitation_harmonics(const ExcitationOptions& o, double sample_time_s) {
  const double f0 = 1.0 / (o.period_samples * sample_time_s);
  const double top = o.max_hz > 0.0 ? o.max_hz : 0.4 / sample_time_s;
  const int first = std::max(1, static_cast<int>(std::ceil(o.min_hz / f0)));
  const int last = std::min(o.period_samples / 2 - 1, static_cast<int>(std::floor(top / f0)));
  std::set<int> lines;
  if (last < first) return {};
  for (int i = 0; i < o.lines; ++i) {
    const double s = o.lines == 1 ? 0.0 : static_cast<double>(i) / (o.lines - 1);
    lines.insert(
        static_cast<int>(std::lround(first * std::pow(static_cast<double>(last) / first, s))));
  }
  return {lines.begin(), lines.end()};
}

namespace {

// Every channel at one constant velocity: the operating point of the measurement.
class ConstantVelocity final : public Trajectory {
 public:
  ConstantVelocity(double velocity, double duration) : velocity_(velocity), duration_(duration) {}
  std::string_view name() const override { return "constant_velocity"; }
  double duration() const override { return duration_; }
  PathSample evaluate(double t) const override {
    PathSample s;
    t = std::clamp(t, 0.0, duration_);
    s.position = Eigen::Vector2d::Constant(velocity_ * t);
    s.velocity = Eigen::Vector2d::Constant(velocity_);
    return s;
  }

 private:
  double velocity_, duration_;
};

const std::vector<double>& column(const TimeSeries& log, const std::string& name,
                                  std::vector<double>& buffer) {
  const auto it = std::find(log.columns.begin(), log.columns.end(), name);
  if (it == log.columns.end()) throw std::logic_error("the run's log has no column " + name);
  const auto c = static_cast<std::size_t>(it - log.columns.begin());
  const std::size_t width = log.columns.size();
  buffer.resize(static_cast<std::size_t>(log.rows()));
  for (std::size_t r = 0; r < buffer.size(); ++r) buffer[r] = log.values[r * width + c];
  return buffer;
}

}  // namespace

MeasuredResponse measure_response(const Scenario& scenario, const ScenarioController& controller,
                                  int channel, const ExcitationOptions& o) {
  if (o.period_samples < 16 || o.periods < 1 || o.settle_periods < 0 || !(o.amplitude_n > 0.0))
    throw std::invalid_argument(
        "excitation: period >= 16 samples, periods >= 1, settle periods >= 0, amplitude > 0");
  const double ts = scenario.options.sample_time_s;
  const std::vector<int> harmonics = excitation_harmonics(o, ts);
  if (harmonics.empty())
    throw std::invalid_argument("excitation: no harmonic between the frequency bounds");
  const auto n_period = static_cast<std::size_t>(o.period_samples);
  const std::size_t start = n_period * static_cast<std::size_t>(o.settle_periods);
  const std::size_t samples = n_period * static_cast<std::size_t>(o.settle_periods + o.periods);

  // Schroeder phases keep the multisine's crest factor low for a given RMS.
  const double line_amplitude =
      o.amplitude_n * std::sqrt(2.0 / static_cast<double>(harmonics.size()));
  std::vector<double> excitation(samples + 1, 0.0);
  for (std::size_t k = 0; k <= samples; ++k) {
    double d = 0.0;
    for (std::size_t i = 0; i < harmonics.size(); ++i) {
      const double phase =
          -kPi * static_cast<double>(i * (i + 1)) / static_cast<double>(harmonics.size());
      d += line_amplitude * std::sin(2.0 * kPi * harmonics[i] * static_cast<double>(k % n_period) /
                                         static_cast<double>(n_period) +
                                     phase);
    }
    excitation[k] = d;
  }

  SimulationOptions options = scenario.options;
  options.duration_s = static_cast<double>(samples) * ts;
  options.log_every = 1;
  options.metrics.contour = false;
  options.initial_offset_m.clear();
  options.monitor = RunMonitor{};
  options.command_excitation = {};
  options.command_excitation[static_cast<std::size_t>(channel)] = &excitation;
  const ConstantVelocity trajectory(o.velocity_m_s, options.duration_s);
  const SimulationSummary run =
      simulate(*scenario.truth, DisturbanceSet{}, trajectory, *controller.controller, options);

  MeasuredResponse out;
  out.status = run.status;
  out.reason = run.reason;
  if (run.status != RunStatus::kCompleted || run.log.rows() < static_cast<std::int64_t>(samples))
    return out;
  const std::string name = scenario.truth->channel_name(channel);
  std::vector<double> ref, pos, vel, force, command;
  column(run.log, "ref_" + name, ref);
  column(run.log, "pos_" + name, pos);
  column(run.log, "vel_" + name, vel);
  column(run.log, "force_" + name, force);
  column(run.log, "command_" + name, command);
  out.min_velocity_m_s = out.max_velocity_m_s = vel[start];
  for (std::size_t k = start; k < samples; ++k) {
    out.min_velocity_m_s = std::min(out.min_velocity_m_s, vel[k]);
    out.max_velocity_m_s = std::max(out.max_velocity_m_s, vel[k]);
    out.max_applied_force_n = std::max(out.max_applied_force_n, std::abs(force[k]));
    out.saturated = out.saturated || force[k] != command[k];
  }
  out.reversed = o.velocity_m_s != 0.0 && (out.min_velocity_m_s * o.velocity_m_s <= 0.0 ||
                                           out.max_velocity_m_s * o.velocity_m_s <= 0.0);
  if (out.reversed)
    out.reason =
        "the excitation reversed the axis: Coulomb friction was crossed, lower the amplitude or "
        "raise the velocity";
  if (out.saturated) out.reason = "the force limit clipped the command: lower the amplitude";

  const int delay = options.actuator.computation_delay ? 1 : 0;
  const double n = static_cast<double>(n_period);
  std::vector<double> frequency;
  std::vector<Complex> ps, s_values;
  for (const int h : harmonics) {
    Complex e_sum = 0.0, w_sum = 0.0, d_sum = 0.0;
    for (std::size_t k = start; k < samples; ++k) {
      const Complex basis = std::polar(1.0, -2.0 * kPi * h * static_cast<double>(k % n_period) / n);
      e_sum += (ref[k] - pos[k]) * basis;
      w_sum += force[k] * basis;
      d_sum += excitation[k] * basis;
    }
    const double f = h / (n * ts);
    const Complex z = std::polar(1.0, 2.0 * kPi * f * ts);
    frequency.push_back(f);
    ps.push_back(-e_sum / d_sum);  // the position's deviation is minus the tracking error
    s_values.push_back(w_sum / d_sum * std::pow(z, delay));
  }
  LoopResponse& r = out.response;
  r.frequency_hz = frequency;
  r.process_sensitivity = ps;
  for (const Complex s : s_values) {
    r.sensitivity.push_back(s);
    r.complementary.push_back(1.0 - s);
    r.open_loop.push_back((1.0 - s) / s);
  }
  return out;
}

}  // namespace feedtune
