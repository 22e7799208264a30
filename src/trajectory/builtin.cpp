#include "trajectory/builtin.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace feedtune {

namespace {

using Eigen::Vector2d;

constexpr double kTwoPi = 2.0 * std::numbers::pi;

/// A planar curve q(u) and its first three derivatives with respect to its parameter u.
struct CurveJet {
  Vector2d q;
  Vector2d dq;
  Vector2d d2q;
  Vector2d d3q;
};

/// A time law u(t) and its first three time derivatives [rad, rad/s, rad/s^2, rad/s^3].
struct TimeLawJet {
  double u = 0.0;
  double du = 0.0;
  double d2u = 0.0;
  double d3u = 0.0;
};

/// r(t) = q(u(t)) by the chain rule (Faa di Bruno up to third order):
///   r' = q' u',  r'' = q'' u'^2 + q' u'',  r''' = q''' u'^3 + 3 q'' u' u'' + q' u'''.
PathSample compose(const CurveJet& curve, const TimeLawJet& law) {
  PathSample sample;
  sample.position = curve.q;
  sample.velocity = curve.dq * law.du;
  sample.acceleration = curve.d2q * (law.du * law.du) + curve.dq * law.d2u;
  sample.jerk = curve.d3q * (law.du * law.du * law.du) + curve.d2q * (3.0 * law.du * law.d2u) +
                curve.dq * law.d3u;
  return sample;
}

/// The quintic smoothstep S(s) = 10 s^3 - 15 s^4 + 6 s^5 on [0, 1] and its derivatives.
/// S(0) = 0, S(1) = 1, and S', S'' vanish at both ends, so a motion timed by S starts and
/// stops with zero speed and acceleration.
struct Smoothstep {
  double value;
  double d1;
  double d2;
  double d3;
};

Smoothstep quintic_smoothstep(double s) {
  const double s2 = s * s;
  return {s2 * s * (10.0 - 15.0 * s + 6.0 * s2), 30.0 * s2 * (1.0 - s) * (1.0 - s),
          60.0 * s * (1.0 - s) * (1.0 - 2.0 * s), 60.0 - 360.0 * s + 360.0 * s2};
}

/// The septic smoothstep S(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7 on [0, 1] and its
/// derivatives: S' = 140 s^3 (1 - s)^3, S'' = 420 s^2 (1 - s)^2 (1 - 2s),
/// S''' = 840 s (1 - s) (1 - 5s + 5s^2). S(0) = 0, S(1) = 1, and S', S'', S''' vanish at both
/// ends, so a motion timed by S also starts and stops with zero jerk: its jerk is continuous
/// with the rest before and after it, which the quintic's S'''(0) = 60 does not give.
Smoothstep septic_smoothstep(double s) {
  const double s2 = s * s;
  const double g = s * (1.0 - s);
  return {s2 * s2 * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s))), 140.0 * g * g * g,
          420.0 * g * g * (1.0 - 2.0 * s), 840.0 * g * (1.0 - 5.0 * s + 5.0 * s2)};
}

void require_positive(double value, const char* what) {
  if (!(std::isfinite(value) && value > 0.0)) {
    throw std::invalid_argument(std::string(what) + " must be finite and positive, got " +
                                std::to_string(value));
  }
}

// ---------------------------------------------------------------------------------------
// Butterfly

class Butterfly final : public Trajectory {
 public:
  explicit Butterfly(const ButterflyOptions& options) : options_(options) {}

  std::string_view name() const override { return "butterfly"; }
  double duration() const override { return options_.period_s; }

  PathSample evaluate(double t) const override {
    const double period = options_.period_s;
    const double tau = std::clamp(t, 0.0, period) / period;
    const Smoothstep step = quintic_smoothstep(tau);
    const TimeLawJet law{kTwoPi * step.value, kTwoPi * step.d1 / period,
                         kTwoPi * step.d2 / (period * period),
                         kTwoPi * step.d3 / (period * period * period)};
    return compose(curve(law.u), law);
  }

 private:
  // x = A sin(u) r(u), y = A (cos(u) r(u) - (e - 2)) with r = exp(cos u) - 2 cos 4u.
  // The products are differentiated by Leibniz' rule, using the derivatives of r:
  //   r'   = -sin u e^cos u + 8 sin 4u
  //   r''  = (sin^2 u - cos u) e^cos u + 32 cos 4u
  //   r''' = sin u (1 + 3 cos u - sin^2 u) e^cos u - 128 sin 4u
  CurveJet curve(double u) const {
    const double amplitude = options_.amplitude_m;
    const double s = std::sin(u);
    const double c = std::cos(u);
    // sin 4u and cos 4u by doubling twice (one sincos fewer per evaluation: the simulator and
    // the contour search evaluate the path several times per sample); each doubling adds
    // about an ulp of 1 in absolute terms.
    const double s2 = 2.0 * s * c, c2 = (c - s) * (c + s);
    const double s4 = 2.0 * s2 * c2, c4 = (c2 - s2) * (c2 + s2);
    const double ec = std::exp(c);
    const double r0 = ec - 2.0 * c4;
    const double r1 = -s * ec + 8.0 * s4;
    const double r2 = (s * s - c) * ec + 32.0 * c4;
    const double r3 = s * (1.0 + 3.0 * c - s * s) * ec - 128.0 * s4;
    // Offset that puts u = 0, where r = e - 2, at the origin.
    const double y_offset = std::numbers::e - 2.0;

    CurveJet jet;
    jet.q = amplitude * Vector2d(s * r0, c * r0 - y_offset);
    jet.dq = amplitude * Vector2d(c * r0 + s * r1, -s * r0 + c * r1);
    jet.d2q = amplitude * Vector2d(-s * r0 + 2.0 * c * r1 + s * r2,  //
                                   -c * r0 - 2.0 * s * r1 + c * r2);
    jet.d3q = amplitude * Vector2d(-c * r0 - 3.0 * s * r1 + 3.0 * c * r2 + s * r3,
                                   s * r0 - 3.0 * c * r1 - 3.0 * s * r2 + c * r3);
    return jet;
  }

  ButterflyOptions options_;
};

// ---------------------------------------------------------------------------------------
// Circle

class Circle final : public Trajectory {
 public:
  explicit Circle(const CircleOptions& options) : options_(options) {}

  std::string_view name() const override { return "circle"; }
  double duration() const override { return options_.duration_s; }

  PathSample evaluate(double t) const override {
    const double clamped = std::clamp(t, 0.0, options_.duration_s);
    const double omega = kTwoPi * options_.frequency_hz;
    const TimeLawJet phase = phase_law(clamped);
    const TimeLawJet law{omega * phase.u, omega * phase.du, omega * phase.d2u, omega * phase.d3u};

    const double radius = options_.radius_m;
    const double s = std::sin(law.u);
    const double c = std::cos(law.u);
    CurveJet jet;
    jet.q = radius * Vector2d(s, c - 1.0);
    jet.dq = radius * Vector2d(c, -s);
    jet.d2q = radius * Vector2d(-s, -c);
    jet.d3q = radius * Vector2d(-c, s);
    if (!options_.clockwise) {
      for (Vector2d* v : {&jet.q, &jet.dq, &jet.d2q, &jet.d3q}) v->x() = -v->x();
    }
    return compose(jet, law);
  }

  std::optional<CircleGeometry> circle() const override {
    return CircleGeometry{Vector2d(0.0, -options_.radius_m), options_.radius_m, options_.ramp_in_s,
                          1.0 / options_.frequency_hz};
  }

 private:
  // phi(t) [s]: the circle's own clock. During the ramp phi' follows the quintic smoothstep
  // from 0 to 1, so phi = Tr g(t/Tr) with g(s) = 5/2 s^4 - 3 s^5 + s^6 (g' = S, g(1) = 1/2).
  // At t = Tr, phi = Tr/2, phi' = 1 and phi'' = phi''' = 0, matching phi = t - Tr/2: the
  // join is continuous up to jerk.
  TimeLawJet phase_law(double t) const {
    const double ramp = options_.ramp_in_s;
    if (ramp <= 0.0) return {t, 1.0, 0.0, 0.0};
    if (t >= ramp) return {t - 0.5 * ramp, 1.0, 0.0, 0.0};
    const double s = t / ramp;
    const double s2 = s * s;
    const double g = s2 * s2 * (2.5 - 3.0 * s + s2);
    const Smoothstep step = quintic_smoothstep(s);
    return {ramp * g, step.value, step.d1 / ramp, step.d2 / (ramp * ramp)};
  }

  CircleOptions options_;
};

// ---------------------------------------------------------------------------------------
// Heart

// Coefficients of the heart curve at scale 1 [m]:
//   x = kHeartX sin^3 th,  y = sum_k kHeartY[k-1] cos(k th) + kHeartYOffset.
constexpr double kHeartX = 0.06;
constexpr double kHeartY[4] = {0.065, -0.025, -0.01, -0.005};
constexpr double kHeartYOffset = -0.025;

class Heart final : public Trajectory {
 public:
  explicit Heart(const HeartOptions& options) : options_(options) {}

  std::string_view name() const override { return "heart"; }
  double duration() const override { return options_.duration_s; }

  PathSample evaluate(double t) const override {
    const double clamped = std::clamp(t, 0.0, options_.duration_s);
    const double rate = kTwoPi / options_.period_s;
    const TimeLawJet law{rate * clamped, rate, 0.0, 0.0};

    const double scale = options_.scale;
    const double s = std::sin(law.u);
    const double c = std::cos(law.u);
    const double kx = scale * kHeartX;

    // d/dth of sin^3: 3 s^2 c, 3 s (2 c^2 - s^2), 3 c (2 c^2 - 7 s^2).
    CurveJet jet;
    jet.q.x() = kx * s * s * s;
    jet.dq.x() = 3.0 * kx * s * s * c;
    jet.d2q.x() = 3.0 * kx * s * (2.0 * c * c - s * s);
    jet.d3q.x() = 3.0 * kx * c * (2.0 * c * c - 7.0 * s * s);

    jet.q.y() = scale * kHeartYOffset;
    jet.dq.y() = 0.0;
    jet.d2q.y() = 0.0;
    jet.d3q.y() = 0.0;
    // sin ku and cos ku by the angle-addition recurrence from (s, c): one sincos per
    // evaluation instead of five (each step adds about an ulp of 1 in absolute terms).
    double sk = 0.0, ck = 1.0;
    for (int k = 1; k <= 4; ++k) {
      const double kd = static_cast<double>(k);
      const double b = scale * kHeartY[k - 1];
      const double next_s = sk * c + ck * s;
      ck = ck * c - sk * s;
      sk = next_s;
      jet.q.y() += b * ck;
      jet.dq.y() -= kd * b * sk;
      jet.d2q.y() -= kd * kd * b * ck;
      jet.d3q.y() += kd * kd * kd * b * sk;
    }
    return compose(jet, law);
  }

 private:
  HeartOptions options_;
};

// ---------------------------------------------------------------------------------------
// Cardioid

class Cardioid final : public Trajectory {
 public:
  explicit Cardioid(const CardioidOptions& options)
      : size_(options.size_m),
        period_(options.period_s),
        duration_(options.duration_s.value_or(options.period_s)) {}

  std::string_view name() const override { return "cardioid"; }
  double duration() const override { return duration_; }

  PathSample evaluate(double t) const override {
    // th = 2 pi (D / T) S(t / D): one smoothstep over the whole motion, D / T traversals.
    const double tau = std::clamp(t, 0.0, duration_) / duration_;
    const Smoothstep step = septic_smoothstep(tau);
    const double rate = kTwoPi / period_;  // th' = rate S'(tau)
    const TimeLawJet law{rate * duration_ * step.value, rate * step.d1, rate * step.d2 / duration_,
                         rate * step.d3 / (duration_ * duration_)};
    return compose(curve(law.u), law);
  }

 private:
  // x = a (1 - cos th) cos th = a (cos th - cos 2th / 2 - 1/2),
  // y = a (1 - cos th) sin th = a (sin th - sin 2th / 2): the derivatives follow from the
  // second forms. The position uses the first, with 1 - cos th = 2 sin^2(th / 2), so that
  // near the cusp it keeps its relative accuracy instead of cancelling to a few ulps of a.
  // Every trigonometric value comes from one sincos of th / 2, by doubling (each doubling
  // adds about an ulp of 1 in absolute terms), so an evaluation costs one sincos, not three.
  CurveJet curve(double th) const {
    const double half = std::sin(0.5 * th);
    const double half_c = std::cos(0.5 * th);
    const double s = 2.0 * half * half_c;
    const double c = (half_c - half) * (half_c + half);
    const double s2 = 2.0 * s * c;
    const double c2 = (c - s) * (c + s);
    const double radius = 2.0 * size_ * half * half;  // a (1 - cos th)

    CurveJet jet;
    jet.q = radius * Vector2d(c, s);
    jet.dq = size_ * Vector2d(-s + s2, c - c2);
    jet.d2q = size_ * Vector2d(-c + 2.0 * c2, -s + 2.0 * s2);
    jet.d3q = size_ * Vector2d(s - 4.0 * s2, -c + 4.0 * c2);
    return jet;
  }

  double size_;      // a [m]
  double period_;    // T [s]
  double duration_;  // D [s]
};

// ---------------------------------------------------------------------------------------
// Step

class Step final : public Trajectory {
 public:
  explicit Step(const StepOptions& options) : options_(options) {}

  std::string_view name() const override { return "step"; }
  double duration() const override { return options_.duration_s; }

  PathSample evaluate(double t) const override {
    PathSample sample;
    if (t >= options_.time_s) sample.position = options_.size_m;
    return sample;
  }

  std::optional<PointToPointMove> move() const override {
    return PointToPointMove{Vector2d::Zero(), options_.size_m, options_.time_s, options_.time_s};
  }

 private:
  StepOptions options_;
};

// ---------------------------------------------------------------------------------------
// S-curve

class SCurve final : public Trajectory {
 public:
  explicit SCurve(const SCurveOptions& options) : options_(options) {
    const Vector2d delta = options.to_m - options.from_m;
    length_ = delta.norm();
    direction_ = delta / length_;
    double v = std::numeric_limits<double>::infinity();
    double a = v, j = v;
    for (int i = 0; i < 2; ++i) {
      const double u = std::abs(direction_[i]);
      if (u == 0.0) continue;
      v = std::min(v, options.max_velocity_m_per_s[i] / u);
      a = std::min(a, options.max_acceleration_m_per_s2[i] / u);
      j = std::min(j, options.max_jerk_m_per_s3[i] / u);
    }
    // Accelerating from rest to v and back takes v (2 Tj + Ta) of path: the peak velocity is
    // V if the move is long enough, else the v < V whose ramps cover the length (bisection:
    // the distance is increasing in v).
    const auto ramps = [&](double peak_v, double* tj, double* ta) {
      if (peak_v * j >= a * a) {
        *tj = a / j;
        *ta = peak_v / a - *tj;
      } else {
        *tj = std::sqrt(peak_v / j);
        *ta = 0.0;
      }
      return peak_v * (2.0 * *tj + *ta);
    };
    double tj = 0.0, ta = 0.0;
    double peak = v;
    if (ramps(v, &tj, &ta) > length_) {
      double lo = 0.0, hi = v;
      for (int it = 0; it < 200; ++it) {
        const double mid = 0.5 * (lo + hi);
        (ramps(mid, &tj, &ta) > length_ ? hi : lo) = mid;
      }
      peak = lo;
    }
    const double covered = ramps(peak, &tj, &ta);
    const double tv = std::max(0.0, (length_ - covered) / peak);
    const double durations[7] = {tj, ta, tj, tv, tj, ta, tj};
    const double jerks[7] = {j, 0.0, -j, 0.0, -j, 0.0, j};
    // The state at each segment's start, integrated exactly (cubic in time).
    double t = options.start_time_s, p = 0.0, vel = 0.0, acc = 0.0;
    for (int k = 0; k < 7; ++k) {
      segments_[k] = {t, durations[k], jerks[k], p, vel, acc};
      const double d = durations[k], jk = jerks[k];
      p += vel * d + acc * d * d / 2.0 + jk * d * d * d / 6.0;
      vel += acc * d + jk * d * d / 2.0;
      acc += jk * d;
      t += d;
    }
    move_end_ = t;
  }

  std::string_view name() const override { return "s_curve"; }
  double duration() const override { return move_end_ + options_.hold_s; }

  PathSample evaluate(double t) const override {
    double s = 0.0, ds = 0.0, d2s = 0.0, d3s = 0.0;
    if (t >= move_end_) {
      s = length_;
    } else if (t > options_.start_time_s) {
      int k = 6;
      while (k > 0 && t < segments_[k].t0) --k;
      const Segment& g = segments_[k];
      const double tau = t - g.t0;
      s = g.p0 + g.v0 * tau + g.a0 * tau * tau / 2.0 + g.jerk * tau * tau * tau / 6.0;
      ds = g.v0 + g.a0 * tau + g.jerk * tau * tau / 2.0;
      d2s = g.a0 + g.jerk * tau;
      d3s = g.jerk;
    }
    PathSample sample;
    // At rest at the end exactly (from + u L differs from `to` by rounding).
    sample.position = t >= move_end_ ? options_.to_m : Vector2d(options_.from_m + direction_ * s);
    sample.velocity = direction_ * ds;
    sample.acceleration = direction_ * d2s;
    sample.jerk = direction_ * d3s;
    return sample;
  }

  std::optional<PointToPointMove> move() const override {
    return PointToPointMove{options_.from_m, options_.to_m, options_.start_time_s, move_end_};
  }

 private:
  struct Segment {
    double t0, duration, jerk, p0, v0, a0;
  };
  SCurveOptions options_;
  double length_ = 0.0;
  Vector2d direction_ = Vector2d::Zero();
  Segment segments_[7] = {};
  double move_end_ = 0.0;
};

}  // namespace

TrajectoryPtr make_butterfly(const ButterflyOptions& options) {
  require_positive(options.period_s, "butterfly period_s");
  require_positive(options.amplitude_m, "butterfly amplitude_m");
  return std::make_shared<const Butterfly>(options);
}

TrajectoryPtr make_circle(const CircleOptions& options) {
  require_positive(options.radius_m, "circle radius_m");
  require_positive(options.frequency_hz, "circle frequency_hz");
  require_positive(options.duration_s, "circle duration_s");
  if (!(std::isfinite(options.ramp_in_s) && options.ramp_in_s >= 0.0)) {
    throw std::invalid_argument("circle ramp_in_s must be finite and >= 0, got " +
                                std::to_string(options.ramp_in_s));
  }
  if (options.ramp_in_s > options.duration_s) {
    throw std::invalid_argument("circle ramp_in_s (" + std::to_string(options.ramp_in_s) +
                                ") must not exceed duration_s (" +
                                std::to_string(options.duration_s) + ")");
  }
  return std::make_shared<const Circle>(options);
}

TrajectoryPtr make_step(const StepOptions& options) {
  if (!options.size_m.allFinite()) throw std::invalid_argument("step size_m must be finite");
  if (!(std::isfinite(options.time_s) && options.time_s >= 0.0))
    throw std::invalid_argument("step time_s must be finite and >= 0, got " +
                                std::to_string(options.time_s));
  if (!(std::isfinite(options.duration_s) && options.duration_s > options.time_s))
    throw std::invalid_argument("step duration_s (" + std::to_string(options.duration_s) +
                                ") must be finite and exceed time_s (" +
                                std::to_string(options.time_s) + ")");
  return std::make_shared<const Step>(options);
}

TrajectoryPtr make_s_curve(const SCurveOptions& options) {
  for (int i = 0; i < 2; ++i) {
    require_positive(options.max_velocity_m_per_s[i], "s_curve max_velocity_m_per_s");
    require_positive(options.max_acceleration_m_per_s2[i], "s_curve max_acceleration_m_per_s2");
    require_positive(options.max_jerk_m_per_s3[i], "s_curve max_jerk_m_per_s3");
  }
  if (!options.from_m.allFinite() || !options.to_m.allFinite())
    throw std::invalid_argument("s_curve from_m and to_m must be finite");
  if (options.from_m == options.to_m)
    throw std::invalid_argument("s_curve from_m and to_m must differ");
  for (const auto& [value, what] : {std::pair{options.start_time_s, "s_curve start_time_s"},
                                    std::pair{options.hold_s, "s_curve hold_s"}}) {
    if (!(std::isfinite(value) && value >= 0.0))
      throw std::invalid_argument(std::string(what) + " must be finite and >= 0, got " +
                                  std::to_string(value));
  }
  return std::make_shared<const SCurve>(options);
}

TrajectoryPtr make_heart(const HeartOptions& options) {
  require_positive(options.period_s, "heart period_s");
  require_positive(options.duration_s, "heart duration_s");
  require_positive(options.scale, "heart scale");
  return std::make_shared<const Heart>(options);
}

TrajectoryPtr make_cardioid(const CardioidOptions& options) {
  require_positive(options.size_m, "cardioid size_m");
  require_positive(options.period_s, "cardioid period_s");
  if (options.duration_s) require_positive(*options.duration_s, "cardioid duration_s");
  return std::make_shared<const Cardioid>(options);
}

// On the curve, nu = |sin th|^2, so 1 - 2 nu = cos 2th and 2 (1 - 2 nu)^2 - 1 = cos 4th; then
// Om = a cos th - c cos 3th = cos th (a + 3c - 4c cos^2 th) = cos th Xi, hence
// Om^2 = Xi^2 cos^2 th = Xi^2 (1 - nu) and f = 0.
double heart_implicit_function(double x, double y) {
  const double a = kHeartY[0];
  const double b = -kHeartY[1];
  const double c = -kHeartY[2];
  const double d = -kHeartY[3];
  const double rho = -kHeartYOffset;
  const double nu = std::cbrt((x / kHeartX) * (x / kHeartX));
  const double cos2 = 1.0 - 2.0 * nu;
  const double om = y + b * cos2 + d * (2.0 * cos2 * cos2 - 1.0) + rho;
  const double xi = a + 3.0 * c - 4.0 * c * (1.0 - nu);
  return om * om - xi * xi * (1.0 - nu);
}

}  // namespace feedtune
