#include "analysis/frequency_response.h"

#include "plant/feed_drive_plant.h"
#include "plant/gantry_plant.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <unsupported/Eigen/MatrixFunctions>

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

// One channel's PD/PID law and the sensor that gives it its velocity (module comment).
struct ChannelLaw {
  double kp = 0.0, kd = 0.0, ki = 0.0;
  bool integral = false;  // PID: the error integral is a state
  SensorKind sensor = SensorKind::kIdeal;
  double alpha = 0.0;                   // the encoder's velocity low-pass: vf += alpha (dq/ts - vf)
  double l1 = 0.0, l2 = 0.0, l3 = 0.0;  // the observer's gains
  // The channel's nominal model (the controller's): the feedforward's m^ a_ref + c^ v_ref and
  // the observer's prediction, the friction linearised at the operating velocity.
  double nominal_mass = 0.0, nominal_damping = 0.0;
  int sensor_states() const {
    return sensor == SensorKind::kIdeal ? 0 : (sensor == SensorKind::kRealistic ? 2 : 3);
  }
};

// A discrete system s+ = a s + b d with output y = c s + dd d.
struct StateSpace {
  Eigen::MatrixXd a, b, c, dd;
  // y(z) per d(z): c (zI - a)^-1 b + dd.
  Eigen::MatrixXcd at(Complex z) const {
    const auto n = a.rows();
    const Eigen::MatrixXcd m = z * Eigen::MatrixXcd::Identity(n, n) - a.cast<Complex>();
    return c.cast<Complex>() * m.partialPivLu().solve(b.cast<Complex>()) + dd.cast<Complex>();
  }
};

// The sampled-data loop of a plant's channels under PD/PID, linearised (module comment): the
// plant's exact zero-order-hold discretisation x+ = ad x + bd w (w the applied forces), its
// channels' positions c_pos x and true velocities c_vel x, one law and sensor per channel, the
// computation delay. The feed drive's axis is the one-channel case, the gantry three coupled
// channels; `channel` is the one whose loop is broken for L.
struct LinearLoop {
  double ts = 0.0;
  int delay = 0;  // samples between the computed and the applied force (0 or 1)
  int channel = 0;
  Eigen::MatrixXd ad, bd, c_pos, c_vel;
  std::vector<ChannelLaw> laws;
  // Built by finish(): every loop closed (input: forces added to the commands; output: the
  // positions), the loop broken at `channel` (input: its command; output: its law's u), and
  // broken at every channel (inputs: the commands; outputs: the laws' u).
  StateSpace closed, open, open_all;

  int channels() const { return static_cast<int>(laws.size()); }
  // Where channel j's states start in the loop's state [x, per channel: sensor, integral,
  // delayed command].
  std::vector<int> layout() const {
    std::vector<int> start;
    int at = static_cast<int>(ad.rows());
    for (const ChannelLaw& law : laws) {
      start.push_back(at);
      at += law.sensor_states() + (law.integral ? 1 : 0) + delay;
    }
    start.push_back(at);
    return start;
  }

  // One sample of the regulator (reference zero): state s, forces d added to the commands;
  // the command of each channel in the mask `broken` is d alone, its law's output u only read. The
  // same loop as the simulator's (sim/simulator.cpp): sense, compute, add, delay, apply.
  void step(const Eigen::VectorXd& s, const Eigen::VectorXd& d, unsigned broken,
            Eigen::VectorXd& next, Eigen::VectorXd& u) const {
    const std::vector<int> start = layout();
    const auto n = ad.rows();
    const Eigen::VectorXd x = s.head(n);
    const Eigen::VectorXd y = c_pos * x, v_true = c_vel * x;
    next = Eigen::VectorXd::Zero(s.size());
    u = Eigen::VectorXd::Zero(channels());
    Eigen::VectorXd w(channels());
    for (int j = 0; j < channels(); ++j) {
      const ChannelLaw& law = laws[static_cast<std::size_t>(j)];
      int at = start[static_cast<std::size_t>(j)];
      double velocity = v_true[j];
      // Observer: corrected by the reading now, predicted with the applied force below.
      double q_hat = 0.0, v_hat = 0.0, w_hat = 0.0;
      if (law.sensor == SensorKind::kRealistic) {
        const double q_prev = s[at], vf_prev = s[at + 1];
        velocity = (1.0 - law.alpha) * vf_prev + law.alpha * (y[j] - q_prev) / ts;
        next[at] = y[j];
        next[at + 1] = velocity;
      } else if (law.sensor == SensorKind::kObserver) {
        const double innovation = y[j] - s[at];
        q_hat = s[at] + ts * law.l1 * innovation;
        v_hat = s[at + 1] + ts * law.l2 * innovation;
        w_hat = s[at + 2] + ts * law.l3 * innovation;
        velocity = v_hat;
      }
      const int observer_at = at;
      at += law.sensor_states();
      double integral = 0.0;
      if (law.integral) {
        integral = s[at] + ts * y[j];
        next[at++] = integral;
      }
      u[j] = -(law.kp * y[j] + law.ki * integral + law.kd * velocity);
      const double command = ((broken >> j) & 1u ? 0.0 : u[j]) + d[j];
      w[j] = delay == 1 ? s[at] : command;
      if (delay == 1) next[at] = command;
      if (law.sensor == SensorKind::kObserver) {
        next[observer_at] = q_hat + ts * v_hat;
        next[observer_at + 1] =
            v_hat + ts * ((w[j] - law.nominal_damping * v_hat) / law.nominal_mass + w_hat);
        next[observer_at + 2] = w_hat;
      }
    }
    next.head(n) = ad * x + bd * w;
  }

  void finish() {
    const auto size = static_cast<Eigen::Index>(layout().back());
    const auto m = static_cast<Eigen::Index>(channels());
    // The loop with the channels of the mask `broken` open; outputs the laws' u.
    const auto build = [&](unsigned broken) {
      StateSpace out;
      out.a.resize(size, size);
      out.b.resize(size, m);
      Eigen::MatrixXd& cu = out.c;
      Eigen::MatrixXd& du = out.dd;
      cu.resize(m, size);
      du.resize(m, m);
      Eigen::VectorXd next, u;
      const Eigen::VectorXd zero_s = Eigen::VectorXd::Zero(size), zero_d = Eigen::VectorXd::Zero(m);
      for (Eigen::Index k = 0; k < size; ++k) {
        step(Eigen::VectorXd::Unit(size, k), zero_d, broken, next, u);
        out.a.col(k) = next;
        cu.col(k) = u;
      }
      for (Eigen::Index k = 0; k < m; ++k) {
        step(zero_s, Eigen::VectorXd::Unit(m, k), broken, next, u);
        out.b.col(k) = next;
        du.col(k) = u;
      }
      return out;
    };
    closed = build(0u);
    closed.c = Eigen::MatrixXd::Zero(m, size);
    closed.c.leftCols(ad.rows()) = c_pos;
    closed.dd = Eigen::MatrixXd::Zero(m, m);
    open = build(1u << channel);
    open.b = open.b.col(channel).eval();
    open.c = open.c.row(channel).eval();
    open.dd = open.dd.block(channel, channel, 1, 1).eval();
    open_all = build((1u << m) - 1u);
  }

  // L(z): minus the law's output at `channel` per its command, the other channels closed.
  Complex open_loop(Complex z) const { return -open.at(z)(0, 0); }
  // The loop transfer matrix broken at every command: minus the laws' u per the commands.
  Eigen::MatrixXcd loop_matrix(Complex z) const { return -open_all.at(z); }
  // Position of channel `to` per force added to the command of channel `from`, every loop
  // closed (PS on the diagonal).
  Eigen::MatrixXcd process_sensitivity(Complex z) const { return closed.at(z); }
  // The eigenvalues of the closed map, balanced first: its states mix metres, radians and
  // newtons (entries from 1e-9 to 1e7), and the gantry's nearly symmetric carriages give
  // nearly double poles, which an unbalanced matrix puts off by far more than rounding.
  Eigen::VectorXcd poles() const {
    return Eigen::EigenSolver<Eigen::MatrixXd>(balanced(closed.a), false).eigenvalues();
  }
  // D^-1 a D with D diagonal (powers of 2, so exact) making each row's and column's
  // off-diagonal norms alike: Parlett and Reinsch's balancing, as LAPACK's gebal does it.
  static Eigen::MatrixXd balanced(Eigen::MatrixXd a) {
    const Eigen::Index n = a.rows();
    for (bool converged = false; !converged;) {
      converged = true;
      for (Eigen::Index i = 0; i < n; ++i) {
        const double c = a.col(i).cwiseAbs().sum() - std::abs(a(i, i)),
                     r = a.row(i).cwiseAbs().sum() - std::abs(a(i, i));
        if (c == 0.0 || r == 0.0) continue;
        double f = 1.0, cc = c, rr = r;
        while (cc < rr / 2.0) {
          cc *= 2.0;
          rr /= 2.0;
          f *= 2.0;
        }
        while (cc >= rr * 2.0) {
          cc /= 2.0;
          rr *= 2.0;
          f /= 2.0;
        }
        if (cc + rr < 0.95 * (c + r)) {
          converged = false;
          a.col(i) *= f;
          a.row(i) /= f;
        }
      }
    }
    return a;
  }

  // What a reference offset w of channel j adds to its command: the feedback's kp w + kd w'
  // + ki I(w) and the feedforward's m^ w'' + c^ w' (the offset's central-difference rate and
  // acceleration, as the learning trials give them).
  Complex offset_gain(Complex z, int j) const {
    const ChannelLaw& law = laws[static_cast<std::size_t>(j)];
    const Complex zi = 1.0 / z;
    const Complex d1 = (z - zi) / (2.0 * ts), d2 = (z - 2.0 + zi) / (ts * ts);
    const Complex integral = law.integral ? ts / (1.0 - zi) : 0.0;
    return law.kp + law.ki * integral + (law.kd + law.nominal_damping) * d1 + law.nominal_mass * d2;
  }
  // G(z): the positions per reference offsets, through feedforward and feedback.
  Eigen::MatrixXcd offset_to_position(Complex z) const {
    Eigen::MatrixXcd g = process_sensitivity(z);
    for (int j = 0; j < channels(); ++j) g.col(j) *= offset_gain(z, j);
    return g;
  }
};

// The plant's ZOH discretisation of x' = a x + b w over ts: the matrix exponential of the
// augmented [[a, b], [0, 0]] ts holds ad and bd.
void discretise(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double ts, LinearLoop& loop) {
  const auto n = a.rows(), m = b.cols();
  Eigen::MatrixXd augmented = Eigen::MatrixXd::Zero(n + m, n + m);
  augmented.topLeftCorner(n, n) = a * ts;
  augmented.topRightCorner(n, m) = b * ts;
  const Eigen::MatrixXd e = augmented.exp();
  loop.ad = e.topLeftCorner(n, n);
  loop.bd = e.topRightCorner(n, m);
}

// The friction's slope at velocity v: c + L f'(v) (sign-shaped: flat off zero).
double friction_slope(const AxisParameters& axis, const FrictionModel& friction, double v) {
  if (friction.shape != FrictionShape::kSmooth) return axis.viscous;
  const double th = std::tanh(v / friction.velocity_scale);
  return axis.viscous + axis.coulomb * (1.0 - th * th) / friction.velocity_scale;
}

// The linear loop of the scenario's plant with `channel` broken for L, or the reason there is
// none. The gantry is linearised at the path position `position_m` (both coordinates) moving
// at `velocity_m_s` (both), as the measurement's constant-velocity reference puts it.
std::optional<LinearLoop> linear_loop(const Scenario& scenario, const Controller& controller,
                                      int channel, double velocity_m_s, double position_m,
                                      std::string& reason) {
  const auto* drive_plant = dynamic_cast<const FeedDrivePlant*>(scenario.truth.get());
  const auto* gantry_plant = dynamic_cast<const GantryPlant*>(scenario.truth.get());
  if (!drive_plant && !gantry_plant) {
    reason = fmt::format("the analytic response is for the feed drive and the gantry, not the {}",
                         scenario.truth->model());
    return std::nullopt;
  }
  if (controller.type() != "pd" && controller.type() != "pid") {
    reason = fmt::format("the analytic response is for the linear controllers pd and pid, not {}",
                         controller.type());
    return std::nullopt;
  }
  const FeedDrive& nominal = controller.nominal();
  if (velocity_m_s == 0.0 &&
      (nominal.friction.shape == FrictionShape::kSign ||
       (drive_plant && drive_plant->drive().friction.shape == FrictionShape::kSign))) {
    reason = "sign-shaped Coulomb friction has no linearisation at rest";
    return std::nullopt;
  }
  LinearLoop loop;
  loop.ts = scenario.options.sample_time_s;
  loop.delay = scenario.options.actuator.computation_delay ? 1 : 0;
  std::vector<int> channels;
  if (drive_plant) {
    // One axis, decoupled: m q'' + (c + L f'(v0)) q' = w.
    const FeedDrive& drive = drive_plant->drive();
    const AxisParameters& p = drive.axes.at(static_cast<std::size_t>(channel));
    const double c = friction_slope(p, drive.friction, velocity_m_s);
    Eigen::Matrix2d a;
    a << 0.0, 1.0, 0.0, -c / p.mass;
    discretise(a, Eigen::Vector2d(0.0, 1.0 / p.mass), loop.ts, loop);
    loop.c_pos = Eigen::RowVector2d(1.0, 0.0);
    loop.c_vel = Eigen::RowVector2d(0.0, 1.0);
    channels = {channel};
    loop.channel = 0;
  } else {
    const GantryParameters& gp = gantry_plant->parameters();
    const Eigen::Vector3d x0 = Eigen::Vector3d::Constant(position_m);
    const Eigen::Vector3d q0 = gantry_coordinates<double>(gp, x0);
    const Eigen::Vector3d qd0(velocity_m_s, 0.0, velocity_m_s / std::cos(q0[1]));
    const GantryLinearisation lin = linearise_gantry(gp, q0, qd0);
    discretise(lin.a, lin.b, loop.ts, loop);
    loop.c_pos = lin.position;
    loop.c_vel = lin.velocity;
    channels = {0, 1, 2};
    loop.channel = channel;
  }
  const SensorModel& sensor = scenario.options.sensor;
  const GainVector& gains = controller.gains();
  const double wo = 2.0 * kPi * sensor.observer_bandwidth_hz;
  for (const int c : channels) {
    ChannelLaw law;
    law.kp = gains.value(gains.index("kp"));
    law.kd = gains.value(gains.index("kd"));
    law.integral = controller.type() == "pid";
    law.ki = law.integral ? gains.value(gains.index("ki")) : 0.0;
    law.sensor = sensor.kind;
    law.alpha = 1.0 - std::exp(-2.0 * kPi * sensor.velocity_filter_hz * loop.ts);
    law.l1 = 3.0 * wo;
    law.l2 = 3.0 * wo * wo;
    law.l3 = wo * wo * wo;
    const AxisParameters& n = nominal.axes.at(static_cast<std::size_t>(c));
    law.nominal_mass = n.mass;
    law.nominal_damping = friction_slope(n, nominal.friction, velocity_m_s);
    loop.laws.push_back(law);
  }
  loop.finish();
  return loop;
}

double spectral_radius(const LinearLoop& loop) { return loop.poles().cwiseAbs().maxCoeff(); }

}  // namespace

AnalyticResponse analytic_response(const Scenario& scenario, const Controller& controller,
                                   int channel, double velocity_m_s,
                                   const std::vector<double>& frequency_hz, double position_m) {
  AnalyticResponse out;
  const std::optional<LinearLoop> loop =
      linear_loop(scenario, controller, channel, velocity_m_s, position_m, out.reason);
  if (!loop) return out;
  std::vector<Complex> open_loop, plant_response;
  for (const double f : frequency_hz) {
    const Complex z = std::polar(1.0, 2.0 * kPi * f * loop->ts);
    open_loop.push_back(loop->open_loop(z));
    plant_response.push_back(loop->process_sensitivity(z)(loop->channel, loop->channel));
  }
  out.available = true;
  out.spectral_radius = spectral_radius(*loop);
  out.closed_loop_stable = out.spectral_radius < 1.0;
  out.response = response_from_open_loop(frequency_hz, std::move(open_loop));
  out.response.process_sensitivity = std::move(plant_response);
  return out;
}

Complex analytic_open_loop_at(const Scenario& scenario, const Controller& controller, int channel,
                              double velocity_m_s, Complex z, double position_m) {
  std::string reason;
  const std::optional<LinearLoop> loop =
      linear_loop(scenario, controller, channel, velocity_m_s, position_m, reason);
  if (!loop) throw std::invalid_argument(reason);
  return loop->open_loop(z);
}

Complex analytic_return_difference_at(const Scenario& scenario, const Controller& controller,
                                      double velocity_m_s, Complex z, double position_m) {
  std::string reason;
  const std::optional<LinearLoop> loop =
      linear_loop(scenario, controller, 0, velocity_m_s, position_m, reason);
  if (!loop) throw std::invalid_argument(reason);
  const auto m = static_cast<Eigen::Index>(loop->channels());
  return (Eigen::MatrixXcd::Identity(m, m) + loop->loop_matrix(z)).determinant();
}

std::vector<Complex> analytic_closed_loop_poles(const Scenario& scenario,
                                                const Controller& controller, int channel,
                                                double velocity_m_s, double position_m,
                                                double channel_gain_scale) {
  std::string reason;
  std::optional<LinearLoop> loop =
      linear_loop(scenario, controller, channel, velocity_m_s, position_m, reason);
  if (!loop) throw std::invalid_argument(reason);
  if (channel_gain_scale != 1.0) {
    ChannelLaw& law = loop->laws[static_cast<std::size_t>(loop->channel)];
    law.kp *= channel_gain_scale;
    law.kd *= channel_gain_scale;
    law.ki *= channel_gain_scale;
    loop->finish();
  }
  const Eigen::VectorXcd poles = loop->poles();
  return {poles.data(), poles.data() + poles.size()};
}

SensitivityPeak sensitivity_peak(const Scenario& scenario, const Controller& controller,
                                 int channel, double velocity_m_s, double position_m) {
  SensitivityPeak out;
  const std::optional<LinearLoop> loop =
      linear_loop(scenario, controller, channel, velocity_m_s, position_m, out.reason);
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
                                   const std::vector<double>& frequency_hz, double position_m) {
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
      linear_loop(scenario, *controller.controller, channel, velocity_m_s, position_m, out.reason);
  if (!loop) return out;
  out.available = true;
  // The Q filter run forward and backward: |H|^2 of the bilinear, pre-warped Butterworth.
  const double warped_cutoff = std::tan(kPi * law.q_cutoff_hz * loop->ts);
  out.max_factor = out.coupled_max_factor = 0.0;
  const auto m = static_cast<Eigen::Index>(loop->channels());
  for (const double f : frequency_hz) {
    const Complex z = std::polar(1.0, 2.0 * kPi * f * loop->ts);
    const double q = 1.0 / (1.0 + std::pow(std::tan(kPi * f * loop->ts) / warped_cutoff, 4.0));
    const Complex lead = std::pow(z, law.lead_samples);
    // Every channel learns at once: the trial map of the error vector is Q (I - gamma z^lead G).
    const Eigen::MatrixXcd map =
        q * (Eigen::MatrixXcd::Identity(m, m) - law.gain * lead * loop->offset_to_position(z));
    const Complex factor = map(loop->channel, loop->channel);
    const double coupled = Eigen::JacobiSVD<Eigen::MatrixXcd>(map).singularValues()[0];
    out.frequency_hz.push_back(f);
    out.map.push_back(map);
    out.factor.push_back(factor);
    out.residual.push_back(1.0 - q);
    if (std::abs(factor) > out.max_factor) {
      out.max_factor = std::abs(factor);
      out.max_factor_hz = f;
    }
    out.coupled_max_factor = std::max(out.coupled_max_factor, coupled);
  }
  out.monotonic = out.coupled_max_factor < 1.0;
  return out;
}

void add_loop_figures(const Scenario& scenario, const ScenarioController& controller,
                      ScenarioRun& run) {
  const ExcitationOptions defaults;
  const double velocity = defaults.velocity_m_s;
  const double position = operating_position_m(defaults, scenario.options.sample_time_s);
  const auto write = [](const SensitivityPeak& peak, AxisMetrics& axis) {
    axis.has_loop = true;
    axis.closed_loop_stable = peak.closed_loop_stable;
    axis.sensitivity_peak_db = peak.peak_db;
    axis.sensitivity_peak_hz = peak.frequency_hz;
  };
  const int channels = scenario.truth->channels();
  for (int c = 0; c < channels; ++c) {
    const SensitivityPeak peak =
        sensitivity_peak(scenario, *controller.controller, c, velocity, position);
    if (!peak.available) return;
    const auto k = static_cast<std::size_t>(c);
    if (k < run.summary.metrics.axes.size()) write(peak, run.summary.metrics.axes[k]);
    for (SimulationSummary& trial : run.trials) {
      if (k < trial.metrics.axes.size()) write(peak, trial.metrics.axes[k]);
    }
  }
}

double operating_position_m(const ExcitationOptions& o, double sample_time_s) {
  return o.velocity_m_s * sample_time_s * o.period_samples * (o.settle_periods + 0.5 * o.periods);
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
