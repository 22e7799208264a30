// Closed-loop cost benchmark: what one channel-step of feedtune::simulate() costs, on both
// plants, against flat, hand-written loops of the same maths built with the same flags.
//   feed drive: paper 000's drive on the butterfly (per axis-step, Ts 1e-4 s, 4 RK4 sub-steps);
//   gantry: paper 001's flexure-linked gantry on paper 001's circle (per carriage-step,
//           Ts 5e-5 s, 2 RK4 sub-steps; make_gantry_case()).
//
// Benchmarks (one iteration = one whole run; the counter time_per_channel_step is the CPU time
// of a run divided by its control samples x channels):
//   flat/<law type>           the feed drive's yardsticks for pd, pid, gismc (C1),
//                             modified_adaptive_smc (C2), smc_learning (C3):
//                             flat_pd_closed_loop<law>() with flat_channel_law<law>()
//   flat/so_rtsm, flat/artsm  the sliding-mode yardsticks: flat_smc_closed_loop() below, the
//                             recursive terminal SMC law without / with the proportional
//                             adaptive terms
//   flat_nopow/<smc type>     the same flat SMC loop with every std::pow(|x|, y) replaced by
//                             the stand-in |x| * y (keeps the data dependence), so that
//                             flat/<type> - flat_nopow/<type> is what the fractional powers cost
//   flat_gantry/<law type>    the gantry's yardsticks for the same five types:
//                             flat_gantry_closed_loop<law>() (no Plant, no virtual call, no
//                             Controller)
//   flat_gantry_<variant>/gismc  the C1 loop with work simulate() does added back
//                             (kFlatGantryVariants), to split framework - flat into its parts
//   flat_simd/pd, flat_simd/artsm  the flat SIMD yardstick of the lockstep engine (issue 17,
//                             item 6; simd_yardstick.{h,cpp}): flat/pd's and flat/artsm's maths
//                             for 64 axis-loops at once in xsimd AVX2 batches with xsimd's
//                             vector tanh and pow, 32 copies of the butterfly run (lane 2k axis
//                             x, 2k + 1 axis y), copy k with kp or lam1 scaled by 1 + 0.001 k;
//                             the shared path is evaluated once per sample and broadcast.
//                             Skipped with an error on a CPU without AVX2 and FMA.
//   framework/<type>          simulate() on the feed drive, for every registered type
//   framework/gantry_<type>   simulate() on the gantry, for every registered type
//   framework_contour/...     the same with the exact contour error on (kContourControllers),
//                             so the difference is what the contour search costs
//   contour/exact, contour/tracked  the contour metric alone over a recorded run (the
//                             butterfly case with artsm, its contour points and reference
//                             samples recorded once): contour_error() at every sample, and
//                             ContourTracker::next() given the reference sample the simulator
//                             has anyway; per axis-step, with their ratio and the issue's
//                             30 ns target
//   maths/libm_<f>, maths/xsimd_<f>  pow and tanh per argument, the C library against xsimd's
//                             AVX2 + FMA vector maths (README "Lockstep lanes: tried, not
//                             adopted")
// Target (issue): framework costs at most 1.3 x flat for every controller type, both plants.
// Every type has a flat loop of its own on each machine except so_rtsm and artsm on the
// gantry, which are measured against flat_gantry/pd and against flat_gantry/pd plus the
// law's extra cost on the feed drive, flat/<type> - flat/pd (yardstick_of()).
//
// Checks, each failing its benchmark with SkipWithError:
//   - allocations: operator new is counted; a 4 s and an 8 s simulate() run must allocate
//     the same number of times (nothing per step), and the flat loops not at all;
//   - same maths: before it is timed, each flat loop's tracking errors and energies (on the
//     gantry also the flexure dissipation and the stored-energy change) must equal
//     simulate()'s on the same case (they do bit for bit; the stand-in flat_nopow loops are
//     only checked to stay finite: they run a different law);
//   - lanes: before it is timed, every lane of flat_simd/<type> must agree with the scalar
//     flat loop run at that lane's gains (PD within 1e-9 relative on every metric: measured bit
//     for bit; ARTSM, which chatters, statistically: RMS error and energies within 5%).
//
// After the benchmarks it prints the medians over the repetitions, framework / flat per type
// and machine, flat / flat_simd (the SIMD gain) and framework / flat_simd against the
// lockstep target 1.5, the gantry's breakdown and the allocation counts. Extra flag after Google
// Benchmark's own: --duration_s=<s>, the simulated time per run (default 10 s, the whole
// butterfly; the gantry runs min(--duration_s, 1.25 s), its circle).

#include "controller/registry.h"
#include "disturbance/disturbance.h"
#include "metrics/contour_error.h"
#include "plant/feed_drive.h"
#include "plant/gantry_plant.h"
#include "sim/simulator.h"
#include "simd_yardstick.h"
#include "trajectory/builtin.h"

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <random>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <new>
#include <string>
#include <string_view>
#include <vector>

// ---------------------------------------------------------------------------------------
// Allocation counter: every global operator new of the program goes through here.

namespace {

std::atomic<long long> g_allocations{0};

long long allocations_so_far() { return g_allocations.load(std::memory_order_relaxed); }

void* counted_allocate(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}

void* counted_allocate(std::size_t size, std::align_val_t alignment) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const auto align = static_cast<std::size_t>(alignment);
  // aligned_alloc wants a size that is a non-zero multiple of the alignment.
  const std::size_t rounded = std::max<std::size_t>(1, (size + align - 1) / align) * align;
  if (void* p = std::aligned_alloc(align, rounded)) return p;
  throw std::bad_alloc();
}

}  // namespace

void* operator new(std::size_t size) { return counted_allocate(size); }
void* operator new[](std::size_t size) { return counted_allocate(size); }
void* operator new(std::size_t size, std::align_val_t a) { return counted_allocate(size, a); }
void* operator new[](std::size_t size, std::align_val_t a) { return counted_allocate(size, a); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return counted_allocate(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return counted_allocate(size);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace {

using namespace feedtune;

// ---------------------------------------------------------------------------------------
// The case every benchmark runs.

// Every registered controller type (controller_types()) is measured through the framework on
// both machines. Controller types with a flat feed-drive yardstick of their own
// (flat_loop_of()):
const std::vector<std::string> kFlatControllers = {
    "pd", "pid", "so_rtsm", "artsm", "gismc", "modified_adaptive_smc", "smc_learning"};
// Controller types with a flat gantry yardstick of their own (flat_gantry_loop_of()).
const std::vector<std::string> kFlatGantryControllers = {"pd", "pid", "gismc",
                                                         "modified_adaptive_smc", "smc_learning"};
// The types also measured with the exact contour error (framework_contour/...).
const std::vector<std::string> kContourControllers = {"pd", "so_rtsm", "artsm", "gismc"};

/// The flat loop framework/<type> (gantry false) or framework/gantry_<type> is measured
/// against: its own where one exists (kFlatControllers, kFlatGantryControllers), else PD's on
/// the same machine. `law_offset` marks the gantry types without one (so_rtsm, artsm), whose
/// law is far dearer than PD's (fractional powers): their ratio is also printed against the
/// yardstick plus the law's extra cost on the feed drive, flat/<type> - flat/pd per
/// channel-step.
struct Yardstick {
  std::string flat;
  bool law_offset = false;
};

Yardstick yardstick_of(const std::string& type, bool gantry) {
  const auto has = [&](const std::vector<std::string>& list) {
    return std::find(list.begin(), list.end(), type) != list.end();
  };
  if (has(gantry ? kFlatGantryControllers : kFlatControllers)) {
    return {(gantry ? "flat_gantry/" : "flat/") + type};
  }
  return {gantry ? "flat_gantry/pd" : "flat/pd", gantry && (type == "so_rtsm" || type == "artsm")};
}

constexpr double kSampleTime = 1e-4;  // Ts [s]
constexpr int kSubsteps = 4;          // RK4 steps per sample
// The allocation check compares runs of these two durations [s]. Both are long enough for the
// spectra's Welch segment to have reached its cap (8192 samples, from 32768 samples on:
// default_segment_length()) on both machines, so both runs build FFT plans of the same size:
// a plan's allocations grow with its size, which is set once per run, not per step.
constexpr double kShortRunS = 4.0;
constexpr double kLongRunS = 8.0;
// All benchmarks, PD and sliding mode, run at this Ts. The default SMC gains chatter there
// (paper 000's scenario uses 2.5e-5 s, 1 sub-step), but the runs stay within the abort
// bounds and the cost of the maths per axis-step is what is measured.
// The flat loops repeat simulate()'s operations in the same order, so with these flags the
// two agree bit for bit. The margin tolerates rounding-level drift (a reordered sum in
// simulate() gives ~1e-16) but not a different model; keep flat_rate() in simulate()'s order
// anyway, or the yardstick measures the ordering instead of the framework.
constexpr double kSameMathsTolerance = 1e-9;
constexpr double kFeedDriveC3Gamma = 10.0;  // smc_learning's Gamma on the feed drive [A]

double g_duration_s = 10.0;  // simulated time per benchmarked run [s]; --duration_s

const Paper000Disturbance::Coefficients kDisturbance{};  // paper 000's c0, c_q, c_v, c_a

/// Paper 000 drive (truth = nominal), butterfly, paper 000 disturbance on the reference,
/// ideal sensors, no force limit, the type's default gains.
struct ClosedLoopCase {
  FeedDrive truth;
  DisturbanceSet disturbances;
  TrajectoryPtr path;
  ControllerPtr controller;
  SimulationOptions options;

  /// Control samples n, counted as simulate() does.
  int samples() const {
    return static_cast<int>(std::llround(options.duration_s / options.sample_time_s));
  }
  /// Time unit of the benchmarks: one control sample of one channel (here an axis).
  double channel_steps() const { return static_cast<double>(samples()) * truth.axis_count(); }
  SimulationSummary run() const {
    return simulate(truth, disturbances, *path, *controller, options);
  }
};

ClosedLoopCase make_case(const std::string& type, bool contour, double duration_s) {
  ClosedLoopCase c;
  c.truth = paper000_feed_drive();
  c.disturbances.add(
      std::make_shared<Paper000Disturbance>(Paper000Disturbance::Form::kReference, kDisturbance),
      {});
  c.path = make_butterfly(ButterflyOptions{});
  GainVector gains(controller_gain_specs(type));
  // C3's fixed default Gamma = 1 A is too weak for paper 000's axes on the butterfly (the x
  // axis leaves the 50 mm tracking bound at 0.29 s); at its upper bound it stays in.
  if (type == "smc_learning") gains.set("gamma_initial", kFeedDriveC3Gamma);
  c.controller = make_controller(type, gains, c.truth, kSampleTime);
  c.options.duration_s = duration_s;
  c.options.sample_time_s = kSampleTime;
  c.options.substeps = kSubsteps;
  c.options.sensor.kind = SensorKind::kIdeal;
  c.options.metrics.contour = contour;
  return c;
}

// ---------------------------------------------------------------------------------------
// The yardstick: one flat loop of the maths simulate() runs for this case, written by hand.
//
// Same as simulate(): the same Trajectory object's evaluate() (called, not inlined) at
// t = 0, at every t_k including t_n and at every interval midpoint; the PD + model
// feedforward law at t_k; the paper 000 reference-form disturbance evaluated at the midpoint
// and held; the ideal-force and copper energies; per-axis RK4 with `substeps` steps of the
// smooth-friction plant augmented by the same 5 energy quadratures; tracking-error sums.
// Left out, as a hand-written loop for this case would: the zero disturbance-feedback terms,
// the clamp to an infinite force limit, finiteness and abort checks, the sensor call, the
// true acceleration after the step (ideal sensors only pass it on; PD ignores it), the
// control-signal metrics, virtual dispatch to the controller and the disturbance set.

// The channel laws of the flat loops with a law of their own per channel (both machines),
// each written out as its controller class computes it, with ideal sensors and no force
// limit:
//   pd, pid: e = r - y, feedforward m0 r'' + c0 r' + L0 tanh(r' / v_s) (model_feedforward),
//     force = feedforward + kp e + kd e' (+ ki z after z += Ts e: PidController; its
//     anti-windup never triggers without a limit);
//   gismc (C1), modified_adaptive_smc (C2), smc_learning (C3), IterativeSmc: e = y - r,
//     s = unit (lambda e + e'), force = Ku (-Gamma tanh(a s / 2)), then Gamma = max(0,
//     Gamma + Ts Gamma_bar |s|) (C1), Gamma_bar |s| sgn(|s| - eps) (C2), fixed (C3; the
//     class adds Ts 0 |s|, which changes no bit); the anti-windup test against the infinite
//     limit is left out.
enum class FlatLaw { kPd, kPid, kGismc, kModifiedAdaptive, kTraditional };

struct FlatLawGains {
  double kp = 0.0, kd = 0.0, ki = 0.0;  ///< pd, pid [N/m], [N s/m], [N/(m s)]
  double lambda = 0.0, a = 0.0, gamma_initial = 0.0, unit = 0.0, gamma_bar = 0.0,
         epsilon = 0.0;  ///< C1, C2, C3, as IterativeSmc reads them
};

FlatLawGains flat_law_gains(const Controller& c) {
  const GainVector& g = c.gains();
  const auto get = [&](const char* name) { return g.index(name) >= 0 ? g[name] : 0.0; };
  return {get("kp"),          get("kd"),        get("ki"),
          get("lambda"),      get("a"),         get("gamma_initial"),
          get("length_unit"), get("gamma_bar"), get("epsilon")};
}

/// The channel state's start: Gamma(0) for the SMC laws, the integral 0 for PID.
template <FlatLaw kLaw>
double flat_law_initial_state(const FlatLawGains& g) {
  return kLaw == FlatLaw::kPd || kLaw == FlatLaw::kPid ? 0.0 : g.gamma_initial;
}

/// One channel's force at t_k from the reference (r, r', r'') and the measured (y, y');
/// `state` is PID's error integral or the SMC's Gamma.
template <FlatLaw kLaw>
inline double flat_channel_law(const FlatLawGains& g, double r, double rv, double ra, double y,
                               double yv, const AxisParameters& m0, double vs, double ku, double ts,
                               double& state) {
  if constexpr (kLaw == FlatLaw::kPd || kLaw == FlatLaw::kPid) {
    const double e = r - y, de = rv - yv;
    const double feedforward = m0.mass * ra + (m0.viscous * rv + m0.coulomb * std::tanh(rv / vs));
    if constexpr (kLaw == FlatLaw::kPd) {
      return feedforward + g.kp * e + g.kd * de;
    } else {
      state += ts * e;
      return feedforward + g.kp * e + g.kd * de + g.ki * state;
    }
  } else {
    const double s = g.unit * (g.lambda * (y - r) + (yv - rv));
    const double force = ku * (-state * std::tanh(0.5 * g.a * s));
    if constexpr (kLaw == FlatLaw::kGismc) {
      state = std::max(0.0, state + ts * (g.gamma_bar * std::abs(s)));
    } else if constexpr (kLaw == FlatLaw::kModifiedAdaptive) {
      state = std::max(
          0.0, state + ts * (g.gamma_bar * std::abs(s) * (std::abs(s) > g.epsilon ? 1.0 : -1.0)));
    }
    return force;
  }
}

/// The FlatLaw of a registered type with a channel law (not so_rtsm, artsm).
FlatLaw flat_law_of(const std::string& type) {
  if (type == "pid") return FlatLaw::kPid;
  if (type == "gismc") return FlatLaw::kGismc;
  if (type == "modified_adaptive_smc") return FlatLaw::kModifiedAdaptive;
  if (type == "smc_learning") return FlatLaw::kTraditional;
  return FlatLaw::kPd;
}

struct FlatProblem {
  const Trajectory* path = nullptr;
  int axes = 0;
  int samples = 0;           ///< n control samples; errors are also recorded at t_n
  double sample_time = 0.0;  ///< Ts [s]
  int substeps = 0;
  double velocity_scale = 0.0;  ///< v_s of the tanh friction [m/s]
  std::array<AxisParameters, kMaxAxes> truth{};
  std::array<AxisParameters, kMaxAxes> nominal{};
  std::array<MotorConstants, kMaxAxes> motors{};
  FlatLawGains law;  ///< pd, pid, gismc, modified_adaptive_smc, smc_learning
  /// Recursive terminal SMC gains (so_rtsm, artsm), as RecursiveTerminalSmc reads them.
  struct Smc {
    double lam1 = 0.0, lam2 = 0.0, g1 = 0.0, g2 = 0.0, lam = 0.0, v_ratio = 0.0, beta = 1.0;
    std::array<double, 4> eta_i_inv{}, eta_p_inv{}, a_initial{};
  } smc;
  Paper000Disturbance::Coefficients disturbance;
};

struct FlatAxisResult {
  double sum_abs_error = 0.0;  ///< [m]
  double sum_sq_error = 0.0;   ///< [m^2]
  double max_abs_error = 0.0;  ///< [m]
  AxisEnergy energy;
};

struct FlatRunResult {
  int samples = 0;  ///< sample instants recorded (n + 1)
  std::array<FlatAxisResult, kMaxAxes> axes{};
};

FlatProblem flat_problem(const ClosedLoopCase& c) {
  FlatProblem p;
  p.path = c.path.get();
  p.axes = c.truth.axis_count();
  p.samples = c.samples();
  p.sample_time = c.options.sample_time_s;
  p.substeps = c.options.substeps;
  p.velocity_scale = c.truth.friction.velocity_scale;
  for (int i = 0; i < p.axes; ++i) {
    const auto a = static_cast<std::size_t>(i);
    p.truth[a] = c.truth.axes[a];
    p.nominal[a] = c.controller->nominal().axes[a];
    p.motors[a] = c.truth.motors[a];
  }
  const GainVector& g = c.controller->gains();
  const std::string type = c.controller->type();
  if (type != "so_rtsm" && type != "artsm") {
    p.law = flat_law_gains(*c.controller);
  } else {
    const bool proportional = c.controller->type() == "artsm";
    p.smc.lam1 = g["lam1"];
    p.smc.lam2 = g["lam2"];
    p.smc.g1 = g["g1"];
    p.smc.g2 = 2.0 * p.smc.g1 / (1.0 + p.smc.g1);
    p.smc.lam = g["lam"];
    p.smc.v_ratio = g["v1_over_v2"];
    p.smc.beta = proportional ? g["beta"] : 1.0;
    for (std::size_t j = 0; j < 4; ++j) {
      const std::string n = std::to_string(j);
      p.smc.eta_i_inv[j] = g["eta_i_inv_" + n];
      p.smc.a_initial[j] = g["a_initial_" + n];
      p.smc.eta_p_inv[j] = proportional ? g["eta_p_inv_" + n] : 0.0;
    }
  }
  p.disturbance = kDisturbance;
  return p;
}

/// Time derivative of [q, q', W_mech, W_mech_no_regen, W_viscous, W_coulomb, W_disturbance].
struct FlatRate {
  double q, v, mechanical, no_regen, viscous, coulomb, disturbance;
};

inline FlatRate flat_rate(const AxisParameters& p, double vs, double d, double tau, double v) {
  const double f = std::tanh(v / vs);
  const double acc = (tau - (p.viscous * v + p.coulomb * f) - d) / p.mass;
  const double power = tau * v;
  return {v, acc, power, std::max(power, 0.0), p.viscous * v * v, p.coulomb * f * v, d * v};
}

/// One sample interval of axis a in the flat loops: the energy books (ideal and copper, at the
/// interval's midpoint reference `mid`) and `substeps` RK4 steps of the true plant from (q, v)
/// with the force tau held, with the quadratures of the mechanical energy terms. Returns the
/// paper 000 disturbance d acting over the interval.
inline double flat_plant_interval(const FlatProblem& pb, std::size_t a, const PathSample& mid,
                                  double tau, double& q, double& v, AxisEnergy& energy) {
  const int i = static_cast<int>(a);
  const double h = pb.sample_time / pb.substeps;
  const double ts = pb.sample_time;
  const double vs = pb.velocity_scale;
  const Paper000Disturbance::Coefficients& c = pb.disturbance;
  const AxisParameters& p = pb.truth[a];
  const MotorConstants& motor = pb.motors[a];
  const double rp = mid.position[i], rv = mid.velocity[i], ra = mid.acceleration[i];
  const double d =
      c.constant_n + c.position_n_per_m * rp + c.velocity_n_s_per_m * rv + c.acceleration_kg * ra;
  const double tau_ideal = p.mass * ra + (p.viscous * rv + p.coulomb * std::tanh(rv / vs)) + d;
  const double i_ideal = tau_ideal / motor.force_constant;
  energy.ideal += (motor.resistance * i_ideal * i_ideal + tau_ideal * rv) * ts;
  const double current = tau / motor.force_constant;
  energy.copper += motor.resistance * current * current * ts;

  double qq = q, vv = v;
  FlatRate w{0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};  // quadratures over this sample
  for (int s = 0; s < pb.substeps; ++s) {
    const FlatRate k1 = flat_rate(p, vs, d, tau, vv);
    const FlatRate k2 = flat_rate(p, vs, d, tau, vv + (0.5 * h) * k1.v);
    const FlatRate k3 = flat_rate(p, vs, d, tau, vv + (0.5 * h) * k2.v);
    const FlatRate k4 = flat_rate(p, vs, d, tau, vv + h * k3.v);
    const double h6 = h / 6.0;
    qq = qq + h6 * (k1.q + 2.0 * k2.q + 2.0 * k3.q + k4.q);
    vv = vv + h6 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v);
    w.mechanical +=
        h6 * (k1.mechanical + 2.0 * k2.mechanical + 2.0 * k3.mechanical + k4.mechanical);
    w.no_regen += h6 * (k1.no_regen + 2.0 * k2.no_regen + 2.0 * k3.no_regen + k4.no_regen);
    w.viscous += h6 * (k1.viscous + 2.0 * k2.viscous + 2.0 * k3.viscous + k4.viscous);
    w.coulomb += h6 * (k1.coulomb + 2.0 * k2.coulomb + 2.0 * k3.coulomb + k4.coulomb);
    w.disturbance +=
        h6 * (k1.disturbance + 2.0 * k2.disturbance + 2.0 * k3.disturbance + k4.disturbance);
  }
  q = qq;
  v = vv;
  energy.mechanical += w.mechanical;
  energy.no_regen_mechanical += w.no_regen;
  energy.viscous += w.viscous;
  energy.coulomb += w.coulomb;
  energy.disturbance += w.disturbance;
  return d;
}

// Kept out of line, like simulate() in the library, so the caller's context cannot be folded in.
// The law per axis is flat_channel_law<kLaw> (PD, PID, C1, C2, C3).
template <FlatLaw kLaw>
[[gnu::noinline]] FlatRunResult flat_pd_closed_loop(const FlatProblem& pb) {
  const int axes = pb.axes;
  const int n = pb.samples;
  const double ts = pb.sample_time;
  const double vs = pb.velocity_scale;

  FlatRunResult out;
  std::array<double, kMaxAxes> q{}, v{}, force{}, law_state{};
  const PathSample start = pb.path->evaluate(0.0);
  for (int i = 0; i < axes; ++i) q[static_cast<std::size_t>(i)] = start.position[i];
  law_state.fill(flat_law_initial_state<kLaw>(pb.law));

  for (int k = 0; k <= n; ++k) {
    const double t = k * ts;
    const PathSample ref = pb.path->evaluate(t);
    for (int i = 0; i < axes; ++i) {
      const auto a = static_cast<std::size_t>(i);
      const double e = std::abs(ref.position[i] - q[a]);
      out.axes[a].sum_abs_error += e;
      out.axes[a].sum_sq_error += e * e;
      out.axes[a].max_abs_error = std::max(out.axes[a].max_abs_error, e);
    }
    ++out.samples;
    if (k == n) break;

    for (int i = 0; i < axes; ++i) {
      const auto a = static_cast<std::size_t>(i);
      const double rv = ref.velocity[i];
      force[a] =
          flat_channel_law<kLaw>(pb.law, ref.position[i], rv, ref.acceleration[i], q[a], v[a],
                                 pb.nominal[a], vs, pb.motors[a].force_constant, ts, law_state[a]);
    }

    const PathSample mid = pb.path->evaluate(t + 0.5 * ts);
    for (int i = 0; i < axes; ++i) {
      const auto a = static_cast<std::size_t>(i);
      flat_plant_interval(pb, a, mid, force[a], q[a], v[a], out.axes[a].energy);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// The sliding-mode yardsticks: the same flat loop with RecursiveTerminalSmc's sampled law
// (see its class comment) inline instead of PD. Per axis at t_k, from the true q, q' and the
// true q'' after the previous interval (what ideal sensors pass on):
//   e = r - q, e' = r' - q', e'' = r'' - q''
//   surface = lam2 sig(e')^g2 + lam1 sig(e)^g1,  sigma = e'' + surface
//   (k = 0: sigmaI = -((e'' + lam2 sig(e')^g2) + lam1 sig(e)^g1) / lam, as initialize() sums)
//   s = sigma + lam sigmaI
//   a_j = aI_j (+ etaP_inv_j |q^(j)| |s|^beta with the proportional terms)
//   tau = m0 (r'' + surface + lam sigmaI) + c0 q' + L0 tanh(q' / v_s) + tau_sw
//   then the forward-Euler integrator steps sigmaI += Ts sig(sigma)^(v1/v2),
//   tau_sw += Ts m0 (sum_j a_j |q^(j)|) sgn(s), aI_j += Ts etaI_inv_j |q^(j)| |s|;
// sig(x)^y = copysign(std::pow(|x|, y), x) as feedtune::signed_power computes it. Then the
// plant interval exactly as flat_pd_closed_loop(), plus the true acceleration after it (the
// next sample's measured q''). Left out, besides what the PD loop leaves out: the
// anti-windup (with no force limit nothing saturates, and the skipped factors are exactly
// 1), the control signals recorded for the metrics, and for so_rtsm (kProportional false)
// the proportional terms whose gains are 0 (RecursiveTerminalSmc skips their power but still
// adds a zero product per gain; skipping them changes no bit).

/// std::pow(|x|, y) of the law (ExactPower), or the stand-in of the flat_nopow benchmarks.
struct ExactPower {
  static double of(double magnitude, double y) { return std::pow(magnitude, y); }
};
struct StandInPower {
  static double of(double magnitude, double y) { return magnitude * y; }
};

/// sig(x)^y, as feedtune::signed_power computes it.
template <class Power>
inline double flat_signed_power(double x, double y) {
  return std::copysign(Power::of(std::abs(x), y), x);
}

template <bool kProportional, class Power>
[[gnu::noinline]] FlatRunResult flat_smc_closed_loop(const FlatProblem& pb) {
  const int axes = pb.axes;
  const int n = pb.samples;
  const double ts = pb.sample_time;
  const double vs = pb.velocity_scale;
  const Paper000Disturbance::Coefficients& c = pb.disturbance;
  const FlatProblem::Smc& g = pb.smc;

  FlatRunResult out;
  std::array<double, kMaxAxes> q{}, v{}, acc{}, force{};
  std::array<double, kMaxAxes> sigma_integral{}, switching{};
  std::array<std::array<double, 4>, kMaxAxes> a_integral{};
  const PathSample start = pb.path->evaluate(0.0);
  for (int i = 0; i < axes; ++i) {
    const auto a = static_cast<std::size_t>(i);
    const AxisParameters& p = pb.truth[a];
    q[a] = start.position[i];
    // The true acceleration at rest with no force, under the disturbance at t = 0.
    const double d = c.constant_n + c.position_n_per_m * start.position[i] +
                     c.velocity_n_s_per_m * start.velocity[i] +
                     c.acceleration_kg * start.acceleration[i];
    acc[a] = (0.0 - (p.viscous * 0.0 + p.coulomb * std::tanh(0.0 / vs)) - d) / p.mass;
    a_integral[a] = g.a_initial;
  }

  for (int k = 0; k <= n; ++k) {
    const double t = k * ts;
    const PathSample ref = pb.path->evaluate(t);
    for (int i = 0; i < axes; ++i) {
      const auto a = static_cast<std::size_t>(i);
      const double e = std::abs(ref.position[i] - q[a]);
      out.axes[a].sum_abs_error += e;
      out.axes[a].sum_sq_error += e * e;
      out.axes[a].max_abs_error = std::max(out.axes[a].max_abs_error, e);
    }
    ++out.samples;
    if (k == n) break;

    for (int i = 0; i < axes; ++i) {
      const auto a = static_cast<std::size_t>(i);
      const AxisParameters& m0 = pb.nominal[a];
      const double e = ref.position[i] - q[a];
      const double de = ref.velocity[i] - v[a];
      const double dde = ref.acceleration[i] - acc[a];
      const double velocity_term = g.lam2 * flat_signed_power<Power>(de, g.g2);
      const double position_term = g.lam1 * flat_signed_power<Power>(e, g.g1);
      const double surface = velocity_term + position_term;
      if (k == 0) sigma_integral[a] = -((dde + velocity_term) + position_term) / g.lam;
      const double sigma = dde + surface;
      const double s = sigma + g.lam * sigma_integral[a];
      const double abs_s = std::abs(s);
      const double magnitude[4] = {1.0, std::abs(q[a]), std::abs(v[a]), std::abs(acc[a])};
      double gain_sum = 0.0;  // sum_j a_j |q^(j)|
      if constexpr (kProportional) {
        const double abs_s_beta = Power::of(abs_s, g.beta);
        for (std::size_t j = 0; j < 4; ++j) {
          gain_sum +=
              (a_integral[a][j] + g.eta_p_inv[j] * magnitude[j] * abs_s_beta) * magnitude[j];
        }
      } else {
        for (std::size_t j = 0; j < 4; ++j) gain_sum += a_integral[a][j] * magnitude[j];
      }
      force[a] = m0.mass * (ref.acceleration[i] + surface + g.lam * sigma_integral[a]) +
                 (m0.viscous * v[a] + m0.coulomb * std::tanh(v[a] / vs)) + switching[a];
      const double sigma_rate = flat_signed_power<Power>(sigma, g.v_ratio);
      const double switching_rate = m0.mass * gain_sum * sign(s);
      sigma_integral[a] += ts * sigma_rate;
      switching[a] += ts * switching_rate;
      for (std::size_t j = 0; j < 4; ++j) {
        a_integral[a][j] += ts * g.eta_i_inv[j] * magnitude[j] * abs_s;
      }
    }

    const PathSample mid = pb.path->evaluate(t + 0.5 * ts);
    for (int i = 0; i < axes; ++i) {
      const auto a = static_cast<std::size_t>(i);
      const AxisParameters& p = pb.truth[a];
      const double tau = force[a];
      const double d = flat_plant_interval(pb, a, mid, tau, q[a], v[a], out.axes[a].energy);
      // The true acceleration at t_(k+1)-, with the force and disturbance of this interval.
      acc[a] = (tau - (p.viscous * v[a] + p.coulomb * std::tanh(v[a] / vs)) - d) / p.mass;
    }
  }
  return out;
}

using FlatLoop = FlatRunResult (*)(const FlatProblem&);

/// The flat loop of a controller type; `exact_powers` false: the stand-in for std::pow.
FlatLoop flat_loop_of(const std::string& type, bool exact_powers) {
  switch (flat_law_of(type)) {
    case FlatLaw::kPd:
      if (type == "pd") return &flat_pd_closed_loop<FlatLaw::kPd>;
      break;  // so_rtsm, artsm
    case FlatLaw::kPid:
      return &flat_pd_closed_loop<FlatLaw::kPid>;
    case FlatLaw::kGismc:
      return &flat_pd_closed_loop<FlatLaw::kGismc>;
    case FlatLaw::kModifiedAdaptive:
      return &flat_pd_closed_loop<FlatLaw::kModifiedAdaptive>;
    case FlatLaw::kTraditional:
      return &flat_pd_closed_loop<FlatLaw::kTraditional>;
  }
  const bool proportional = type == "artsm";
  if (exact_powers) {
    return proportional ? &flat_smc_closed_loop<true, ExactPower>
                        : &flat_smc_closed_loop<false, ExactPower>;
  }
  return proportional ? &flat_smc_closed_loop<true, StandInPower>
                      : &flat_smc_closed_loop<false, StandInPower>;
}

/// Empty when the flat loop reproduces simulate()'s tracking errors and energies on `c`
/// within kSameMathsTolerance (relative), else what differs.
std::string compare_flat_with_framework(const ClosedLoopCase& c, FlatLoop loop, double* worst_out) {
  const SimulationSummary s = c.run();
  if (s.status != RunStatus::kCompleted) return "simulate() stopped early: " + s.reason;
  const FlatRunResult f = loop(flat_problem(c));
  if (f.samples != s.metrics.samples) {
    return "flat loop recorded " + std::to_string(f.samples) + " samples, simulate() " +
           std::to_string(s.metrics.samples);
  }
  double worst = 0.0;
  std::string worst_name;
  const auto check = [&](const std::string& name, double flat, double framework) {
    const double scale = std::max({std::abs(flat), std::abs(framework), 1e-300});
    const double rel = std::abs(flat - framework) / scale;
    if (rel >= worst) {
      worst = rel;
      worst_name = name;
    }
  };
  for (int i = 0; i < c.truth.axis_count(); ++i) {
    const auto a = static_cast<std::size_t>(i);
    const FlatAxisResult& fa = f.axes[a];
    const AxisMetrics& ma = s.metrics.axes[a];
    const std::string axis = "axis " + std::to_string(i) + " ";
    const double samples = f.samples;
    check(axis + "mean |e|", fa.sum_abs_error / samples, ma.tracking.mean_abs);
    check(axis + "rms e", std::sqrt(fa.sum_sq_error / samples), ma.tracking.rms);
    check(axis + "max |e|", fa.max_abs_error, ma.tracking.max_abs);
    check(axis + "copper", fa.energy.copper, ma.energy.copper);
    check(axis + "ideal", fa.energy.ideal, ma.energy.ideal);
    check(axis + "mechanical", fa.energy.mechanical, ma.energy.mechanical);
    check(axis + "no-regen mechanical", fa.energy.no_regen_mechanical,
          ma.energy.no_regen_mechanical);
    check(axis + "viscous", fa.energy.viscous, ma.energy.viscous);
    check(axis + "coulomb", fa.energy.coulomb, ma.energy.coulomb);
    check(axis + "disturbance", fa.energy.disturbance, ma.energy.disturbance);
  }
  if (worst_out) *worst_out = worst;
  if (worst > kSameMathsTolerance) {
    return "flat loop differs from simulate(): " + worst_name + " relative difference " +
           std::to_string(worst);
  }
  return {};
}

// ---------------------------------------------------------------------------------------
// The gantry case: paper 001's flexure-linked gantry (GantryPlant with its default, assumed
// parameters and motors), paper 001's circle (R = 20 mm, 1 Hz, 0.25 s ramp-in; 1.25 s, or
// --duration_s when shorter), Ts = 5e-5 s with 2 RK4 sub-steps (paper 001's scenarios), no
// disturbance (paper 001 has none), ideal sensors (like the feed-drive case: the encoder
// model's rounding costs the framework and a hand-written loop alike, so leaving it out keeps
// the ratio about the engine), no force limit, the type's default gains (for gismc those are
// paper 001's: lambda 6, a 10, Gamma(0) 1, Gamma_bar 1000).

constexpr double kGantrySampleTime = 5e-5;  // Ts [s]
constexpr int kGantrySubsteps = 2;          // RK4 steps per sample
constexpr double kGantryCircleS = 1.25;     // the circle's length with its ramp-in [s]
constexpr int kGantryChannels = 3;          // carriages x1, x2, y

double gantry_duration_s() { return std::min(g_duration_s, kGantryCircleS); }

struct GantryCase {
  std::shared_ptr<const GantryPlant> truth;
  DisturbanceSet disturbances;
  TrajectoryPtr path;
  ControllerPtr controller;
  SimulationOptions options;

  int samples() const {
    return static_cast<int>(std::llround(options.duration_s / options.sample_time_s));
  }
  double channel_steps() const { return static_cast<double>(samples()) * kGantryChannels; }
  SimulationSummary run() const {
    return simulate(*truth, disturbances, *path, *controller, options);
  }
};

GantryCase make_gantry_case(const std::string& type, bool contour, double duration_s) {
  GantryCase c;
  c.truth = std::make_shared<const GantryPlant>(GantryParameters{});
  c.path = make_circle(CircleOptions{
      .radius_m = 0.02, .frequency_hz = 1.0, .duration_s = kGantryCircleS, .ramp_in_s = 0.25});
  c.controller = make_controller(type, GainVector(controller_gain_specs(type)),
                                 c.truth->channel_models(), kGantrySampleTime);
  c.options.duration_s = duration_s;
  c.options.sample_time_s = kGantrySampleTime;
  c.options.substeps = kGantrySubsteps;
  c.options.sensor.kind = SensorKind::kIdeal;
  c.options.metrics.contour = contour;
  return c;
}

// The gantry yardsticks: one flat loop of the maths simulate() runs on GantryPlant, written
// by hand over gantry_dynamics.h's free (inline, templated) functions, with the law inline:
//   gismc (C1), per carriage: e = x - r, s = unit (lambda e + e'), force = Ku (-Gamma
//     tanh(a s / 2)), then Gamma = max(0, Gamma + Ts Gamma_bar |s|) (IterativeSmc);
//   pd: force = m0 r'' + c0 r' + L0 tanh(r' / v_s) + kp (r - x) + kd (r' - x'), with the
//     carriage channel models (GantryPlant::channel_models()) as the nominal axes.
// Same as simulate(): the same Trajectory object's evaluate() at t = 0, at every t_k
// including t_n and at every interval midpoint; channel references x1 = x2 = x_ref,
// y = y_ref; the rest state through gantry_coordinates; the carriage positions and
// velocities x = gantry_carriages(q), x' = J q' that ideal sensors pass on; tracking-error
// sums; the ideal energy of the inverse-dynamics force gantry_motor_forces at the midpoint
// reference (zero yaw) and the copper energy of the applied force; `substeps` RK4 steps of
// the gantry with the forces held, integrating alongside, as GantryPlant::advance does, each
// carriage's mechanical, no-regen mechanical, viscous and Coulomb energy and the flexure
// damping's dissipation; the stored energy at the start and the end.
// Left out, as a hand-written loop for this case would: the disturbance (none: its force and
// its energy quadrature are zero), the carriage accelerations (GantryPlant::channel_kinematics
// solves the dynamics once more per sample for them; C1 and PD do not read them), the
// end-effector point (the contour metric is off), the clamp to an infinite force limit and
// C1's anti-windup test against it, finiteness and abort checks, the sensor call, the
// control-signal metrics, virtual dispatch to the plant, the controller and the disturbance
// set.

using Vector3 = Eigen::Vector3d;

struct FlatGantryProblem {
  const Trajectory* path = nullptr;
  const GantryPlant* plant = nullptr;  ///< only for the flat_gantry_accelerations variants
  int samples = 0;                     ///< n control samples; errors are also recorded at t_n
  double sample_time = 0.0;            ///< Ts [s]
  int substeps = 0;
  GantryParameters truth;
  std::array<AxisParameters, kGantryChannels> nominal{};  ///< carriage channel models
  std::array<MotorConstants, kGantryChannels> motors{};
  double nominal_velocity_scale = 0.0;  ///< v_s of the channel models' tanh friction [m/s]
  FlatLawGains law;
};

struct FlatGantryResult {
  FlatRunResult run;
  double internal_dissipation = 0.0;  ///< flexure damping [J]
  double stored_change = 0.0;         ///< kinetic plus flexure energy, end minus start [J]
};

FlatGantryProblem flat_gantry_problem(const GantryCase& c) {
  FlatGantryProblem p;
  p.path = c.path.get();
  p.plant = c.truth.get();
  p.samples = c.samples();
  p.sample_time = c.options.sample_time_s;
  p.substeps = c.options.substeps;
  p.truth = c.truth->parameters();
  const FeedDrive& models = c.controller->nominal();
  for (std::size_t i = 0; i < kGantryChannels; ++i) {
    p.nominal[i] = models.axes[i];
    p.motors[i] = c.truth->channel_models().motors[i];
  }
  p.nominal_velocity_scale = models.friction.velocity_scale;
  p.law = flat_law_gains(*c.controller);
  return p;
}

/// Time derivative of the gantry's (q, q') and of the quadratures over one sample.
struct FlatGantryRate {
  Vector3 q, qd, mechanical, no_regen, viscous, coulomb;
  double flexure = 0.0;
};

inline FlatGantryRate flat_gantry_rate(const GantryParameters& p, const Vector3& force,
                                       const Vector3& q, const Vector3& qd) {
  const GantryInertia<double> g = gantry_inertia(p, q);
  const Eigen::Matrix3d jac = gantry_jacobian(p, q);
  const Vector3 xd = jac * qd;
  const Vector3 viscous = gantry_carriage_viscous(p, xd), coulomb = gantry_carriage_coulomb(p, xd);
  const Vector3 acc = gantry_acceleration<double>(
      p, q, qd, g, jac, Vector3(force - (viscous + coulomb)), Vector3::Zero());
  const Vector3 power = force.cwiseProduct(xd);
  return {qd,
          acc,
          power,
          power.cwiseMax(0.0),
          viscous.cwiseProduct(xd),
          coulomb.cwiseProduct(xd),
          (p.mu_tau1 + p.mu_tau2) * qd[1] * qd[1]};
}

/// kAdvance, kAccelerations: the diagnostic variants that hand a piece of the loop to the
/// library's GantryPlant (kFlatGantryVariants); they change no value.
template <FlatLaw kLaw, bool kAdvance = false, bool kAccelerations = false>
[[gnu::noinline]] FlatGantryResult flat_gantry_closed_loop(const FlatGantryProblem& pb) {
  const int n = pb.samples;
  const double ts = pb.sample_time;
  const double h = ts / pb.substeps;
  const double h6 = h / 6.0;
  const GantryParameters& p = pb.truth;
  std::array<AxisDisturbance, kMaxAxes> no_disturbance{};
  std::array<AxisMeasurement, kMaxAxes> kinematics{};
  std::array<AxisEnergy, kMaxAxes> plant_channel_energy{};
  PlantEnergy plant_energy;

  FlatGantryResult out;
  std::array<double, kGantryChannels> r{}, rv{}, ra{}, law_state{};
  Vector3 force = Vector3::Zero();
  const auto references = [&](const PathSample& s) {
    r = {s.position[0], s.position[0], s.position[1]};
    rv = {s.velocity[0], s.velocity[0], s.velocity[1]};
    ra = {s.acceleration[0], s.acceleration[0], s.acceleration[1]};
  };
  references(pb.path->evaluate(0.0));
  Vector3 q = gantry_coordinates<double>(p, Vector3(r[0], r[1], r[2]));
  Vector3 qd = Vector3::Zero();
  const double stored_start = gantry_energy<double>(p, q, qd);
  law_state.fill(flat_law_initial_state<kLaw>(pb.law));

  for (int k = 0; k <= n; ++k) {
    const double t = k * ts;
    references(pb.path->evaluate(t));
    Vector3 x, xd;
    if constexpr (kAccelerations) {
      // What simulate() asks the plant for: positions, velocities and accelerations (the
      // same position and velocity maths; the accelerations are kept, unused, as an ideal
      // sensor passes them on to C1 and PD, which ignore them).
      const PlantState state{q[0], q[1], q[2], qd[0], qd[1], qd[2], 0.0, 0.0};
      const std::array<double, kMaxAxes> applied{force[0], force[1], force[2], 0.0};
      pb.plant->channel_kinematics(state, applied.data(), no_disturbance.data(), kinematics.data());
      benchmark::DoNotOptimize(kinematics);
      x = Vector3(kinematics[0].position, kinematics[1].position, kinematics[2].position);
      xd = Vector3(kinematics[0].velocity, kinematics[1].velocity, kinematics[2].velocity);
    } else {
      x = gantry_carriages(p, q);
      xd = gantry_jacobian(p, q) * qd;
    }
    for (std::size_t i = 0; i < kGantryChannels; ++i) {
      const double e = std::abs(r[i] - x[static_cast<Eigen::Index>(i)]);
      out.run.axes[i].sum_abs_error += e;
      out.run.axes[i].sum_sq_error += e * e;
      out.run.axes[i].max_abs_error = std::max(out.run.axes[i].max_abs_error, e);
    }
    ++out.run.samples;
    if (k == n) break;

    for (std::size_t i = 0; i < kGantryChannels; ++i) {
      const auto c = static_cast<Eigen::Index>(i);
      force[c] = flat_channel_law<kLaw>(pb.law, r[i], rv[i], ra[i], x[c], xd[c], pb.nominal[i],
                                        pb.nominal_velocity_scale, pb.motors[i].force_constant, ts,
                                        law_state[i]);
    }

    // The ideal force at the midpoint reference (zero yaw, X = x_ref, Y = y_ref) and the
    // energy books.
    references(pb.path->evaluate(t + 0.5 * ts));
    const Vector3 q_ref(r[0], 0.0, r[2]), qd_ref(rv[0], 0.0, rv[2]), qdd_ref(ra[0], 0.0, ra[2]);
    const Vector3 ideal = gantry_motor_forces<double>(p, q_ref, qd_ref, qdd_ref, Vector3::Zero());
    for (std::size_t i = 0; i < kGantryChannels; ++i) {
      const auto c = static_cast<Eigen::Index>(i);
      const MotorConstants& motor = pb.motors[i];
      AxisEnergy& energy = out.run.axes[i].energy;
      const double i_ideal = ideal[c] / motor.force_constant;
      energy.ideal += (motor.resistance * i_ideal * i_ideal + ideal[c] * rv[i]) * ts;
      const double current = force[c] / motor.force_constant;
      energy.copper += motor.resistance * current * current * ts;
    }

    if constexpr (kAdvance) {
      // The library's sample interval (GantryPlant::advance: the zero disturbance formed
      // and integrated, the augmented state's RK4), called directly (GantryPlant is final).
      PlantState state{q[0], q[1], q[2], qd[0], qd[1], qd[2], 0.0, 0.0};
      const std::array<double, kMaxAxes> applied{force[0], force[1], force[2], 0.0};
      pb.plant->advance(state, applied.data(), no_disturbance.data(), ts, pb.substeps,
                        plant_channel_energy.data(), plant_energy);
      q = Vector3(state[0], state[1], state[2]);
      qd = Vector3(state[3], state[4], state[5]);
      continue;
    }
    FlatGantryRate w{Vector3::Zero(),
                     Vector3::Zero(),
                     Vector3::Zero(),
                     Vector3::Zero(),
                     Vector3::Zero(),
                     Vector3::Zero(),
                     0.0};  // quadratures over this sample
    for (int s = 0; s < pb.substeps; ++s) {
      const FlatGantryRate k1 = flat_gantry_rate(p, force, q, qd);
      const FlatGantryRate k2 = flat_gantry_rate(p, force, Vector3(q + (0.5 * h) * k1.q),
                                                 Vector3(qd + (0.5 * h) * k1.qd));
      const FlatGantryRate k3 = flat_gantry_rate(p, force, Vector3(q + (0.5 * h) * k2.q),
                                                 Vector3(qd + (0.5 * h) * k2.qd));
      const FlatGantryRate k4 =
          flat_gantry_rate(p, force, Vector3(q + h * k3.q), Vector3(qd + h * k3.qd));
      q = q + h6 * (k1.q + 2.0 * k2.q + 2.0 * k3.q + k4.q);
      qd = qd + h6 * (k1.qd + 2.0 * k2.qd + 2.0 * k3.qd + k4.qd);
      w.mechanical = w.mechanical + h6 * (k1.mechanical + 2.0 * k2.mechanical +
                                          2.0 * k3.mechanical + k4.mechanical);
      w.no_regen =
          w.no_regen + h6 * (k1.no_regen + 2.0 * k2.no_regen + 2.0 * k3.no_regen + k4.no_regen);
      w.viscous = w.viscous + h6 * (k1.viscous + 2.0 * k2.viscous + 2.0 * k3.viscous + k4.viscous);
      w.coulomb = w.coulomb + h6 * (k1.coulomb + 2.0 * k2.coulomb + 2.0 * k3.coulomb + k4.coulomb);
      w.flexure = w.flexure + h6 * (k1.flexure + 2.0 * k2.flexure + 2.0 * k3.flexure + k4.flexure);
    }
    for (std::size_t i = 0; i < kGantryChannels; ++i) {
      const auto c = static_cast<Eigen::Index>(i);
      AxisEnergy& energy = out.run.axes[i].energy;
      energy.mechanical += w.mechanical[c];
      energy.no_regen_mechanical += w.no_regen[c];
      energy.viscous += w.viscous[c];
      energy.coulomb += w.coulomb[c];
    }
    out.internal_dissipation += w.flexure;
  }
  if constexpr (kAdvance) {
    for (std::size_t i = 0; i < kGantryChannels; ++i) {
      AxisEnergy& energy = out.run.axes[i].energy;
      const AxisEnergy& e = plant_channel_energy[i];
      energy.mechanical = e.mechanical;
      energy.no_regen_mechanical = e.no_regen_mechanical;
      energy.viscous = e.viscous;
      energy.coulomb = e.coulomb;
      energy.disturbance = e.disturbance;
    }
    out.internal_dissipation = plant_energy.internal_dissipation;
  }
  out.stored_change = gantry_energy<double>(p, q, qd) - stored_start;
  return out;
}

using FlatGantryLoop = FlatGantryResult (*)(const FlatGantryProblem&);

/// Diagnostic variants of the C1 loop (flat_gantry_<variant>/gismc): each hands one piece of
/// the loop to the library's GantryPlant, called directly (no virtual dispatch), so that
/// framework - flat splits into GantryPlant's share and the engine's (simulator.cpp):
///   advance        GantryPlant::advance for the sample interval instead of the hand-written
///                  RK4 (it forms the zero carriage disturbance d = exogenous + k_q x(q) +
///                  k_v x' in every stage and integrates its energy, and steps the augmented
///                  state, quadratures included, through core/rk4.h)
///   accelerations  GantryPlant::channel_kinematics every sample (what simulate() calls: the
///                  carriage accelerations too, the dynamics solved once more) instead of
///                  positions and velocities alone
///   both           the two together: framework - flat_gantry_both is the engine's own cost
const std::vector<std::string> kFlatGantryVariants = {"advance", "accelerations", "both"};

FlatGantryLoop flat_gantry_loop_of(const std::string& type, const std::string& variant = {}) {
  if (variant == "advance") return &flat_gantry_closed_loop<FlatLaw::kGismc, true, false>;
  if (variant == "accelerations") return &flat_gantry_closed_loop<FlatLaw::kGismc, false, true>;
  if (variant == "both") return &flat_gantry_closed_loop<FlatLaw::kGismc, true, true>;
  switch (flat_law_of(type)) {
    case FlatLaw::kPd:
      return &flat_gantry_closed_loop<FlatLaw::kPd>;
    case FlatLaw::kPid:
      return &flat_gantry_closed_loop<FlatLaw::kPid>;
    case FlatLaw::kGismc:
      return &flat_gantry_closed_loop<FlatLaw::kGismc>;
    case FlatLaw::kModifiedAdaptive:
      return &flat_gantry_closed_loop<FlatLaw::kModifiedAdaptive>;
    case FlatLaw::kTraditional:
      return &flat_gantry_closed_loop<FlatLaw::kTraditional>;
  }
  return nullptr;
}

/// Relative difference of two values, for the same-maths checks.
struct WorstDifference {
  double worst = 0.0;
  std::string name;
  void check(const std::string& what, double flat, double framework) {
    const double scale = std::max({std::abs(flat), std::abs(framework), 1e-300});
    const double rel = std::abs(flat - framework) / scale;
    if (rel >= worst) {
      worst = rel;
      name = what;
    }
  }
};

/// As compare_flat_with_framework, for the gantry: the carriages' tracking errors and energies
/// and the machine's flexure dissipation and stored-energy change.
std::string compare_flat_gantry_with_framework(const GantryCase& c, FlatGantryLoop loop,
                                               double* worst_out) {
  const SimulationSummary s = c.run();
  if (s.status != RunStatus::kCompleted) return "simulate() stopped early: " + s.reason;
  const FlatGantryResult f = loop(flat_gantry_problem(c));
  if (f.run.samples != s.metrics.samples) {
    return "flat loop recorded " + std::to_string(f.run.samples) + " samples, simulate() " +
           std::to_string(s.metrics.samples);
  }
  WorstDifference d;
  for (std::size_t a = 0; a < kGantryChannels; ++a) {
    const FlatAxisResult& fa = f.run.axes[a];
    const AxisMetrics& ma = s.metrics.axes[a];
    const std::string carriage = "carriage " + c.truth->channel_name(static_cast<int>(a)) + " ";
    const double samples = f.run.samples;
    d.check(carriage + "mean |e|", fa.sum_abs_error / samples, ma.tracking.mean_abs);
    d.check(carriage + "rms e", std::sqrt(fa.sum_sq_error / samples), ma.tracking.rms);
    d.check(carriage + "max |e|", fa.max_abs_error, ma.tracking.max_abs);
    d.check(carriage + "copper", fa.energy.copper, ma.energy.copper);
    d.check(carriage + "ideal", fa.energy.ideal, ma.energy.ideal);
    d.check(carriage + "mechanical", fa.energy.mechanical, ma.energy.mechanical);
    d.check(carriage + "no-regen mechanical", fa.energy.no_regen_mechanical,
            ma.energy.no_regen_mechanical);
    d.check(carriage + "viscous", fa.energy.viscous, ma.energy.viscous);
    d.check(carriage + "coulomb", fa.energy.coulomb, ma.energy.coulomb);
    d.check(carriage + "disturbance", fa.energy.disturbance, ma.energy.disturbance);  // 0
  }
  d.check("flexure dissipation", f.internal_dissipation,
          s.metrics.plant_energy.internal_dissipation);
  d.check("stored energy change", f.stored_change, s.metrics.plant_energy.stored_change);
  if (worst_out) *worst_out = d.worst;
  if (d.worst > kSameMathsTolerance) {
    return "flat gantry loop differs from simulate(): " + d.name + " relative difference " +
           std::to_string(d.worst);
  }
  return {};
}

// ---------------------------------------------------------------------------------------
// Benchmarks

struct AllocationCheck {
  long long short_run = 0;  ///< allocations of one kShortRunS simulate() run
  long long long_run = 0;   ///< allocations of one kLongRunS run
  std::string failure;      ///< empty when both runs completed and allocated equally
};

std::map<std::string, AllocationCheck> g_allocation_checks;  // by benchmark name
std::map<std::string, double> g_same_maths;                  // flat name -> worst relative diff

template <class Case>
long long allocations_of_one_run(const Case& c, std::string* failure) {
  const long long before = allocations_so_far();
  {
    const SimulationSummary s = c.run();
    if (s.status != RunStatus::kCompleted) *failure = "simulate() stopped early: " + s.reason;
  }
  return allocations_so_far() - before;
}

/// Run once per benchmark name: the benchmark function itself is called once per
/// repetition and per iteration-count trial. `make` is make_case or make_gantry_case.
template <class MakeCase>
const AllocationCheck& allocation_check(const std::string& name, const std::string& type,
                                        bool contour, MakeCase make) {
  const auto found = g_allocation_checks.find(name);
  if (found != g_allocation_checks.end()) return found->second;
  AllocationCheck check;
  check.short_run = allocations_of_one_run(make(type, contour, kShortRunS), &check.failure);
  check.long_run = allocations_of_one_run(make(type, contour, kLongRunS), &check.failure);
  if (check.failure.empty() && check.short_run != check.long_run) {
    check.failure = fmt::format("simulate() allocates per step: {} allocations in a {:g} s run, {} in a {:g} s run",
                                check.short_run, kShortRunS, check.long_run, kLongRunS);
  }
  return g_allocation_checks.emplace(name, check).first->second;
}

/// Runs `run` once per benchmark iteration (what is timed); returns the allocations made.
template <class Run>
long long time_runs(benchmark::State& state, const Run& run) {
  long long allocations = 0;
  for (auto _ : state) {
    const long long before = allocations_so_far();
    const auto result = run();
    allocations += allocations_so_far() - before;
    benchmark::DoNotOptimize(result);
  }
  return allocations;
}

void set_counters(benchmark::State& state, double channel_steps, long long allocations);

/// A flat loop timed: it must not allocate at all (`what` names it when it does).
template <class Run>
void time_flat_loop(benchmark::State& state, const Run& run, double channel_steps,
                    const char* what) {
  const long long allocations = time_runs(state, run);
  if (allocations != 0) {
    state.SkipWithError(what);
    return;
  }
  set_counters(state, channel_steps, allocations);
}

void set_counters(benchmark::State& state, double channel_steps, long long allocations) {
  // Inverted iteration-invariant rate: CPU seconds per channel-step.
  state.counters["time_per_channel_step"] = benchmark::Counter(
      channel_steps, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["allocs_per_run"] =
      benchmark::Counter(static_cast<double>(allocations), benchmark::Counter::kAvgIterations);
}

/// framework/<type> and framework_contour/<type> (make_case, the feed drive),
/// framework/gantry_<type> and framework_contour/gantry_<type> (make_gantry_case).
template <class MakeCase>
void framework_benchmark(benchmark::State& state, const std::string& name, const std::string& type,
                         bool contour, double duration_s, MakeCase make) {
  const AllocationCheck& check = allocation_check(name, type, contour, make);
  if (!check.failure.empty()) {
    state.SkipWithError(check.failure.c_str());
    return;
  }
  const auto c = make(type, contour, duration_s);
  RunStatus status = RunStatus::kCompleted;
  const long long allocations = time_runs(state, [&] {
    SimulationSummary s = c.run();
    status = s.status;
    return s;
  });
  if (status != RunStatus::kCompleted) {
    state.SkipWithError("simulate() stopped early");
    return;
  }
  set_counters(state, c.channel_steps(), allocations);
}

/// flat_gantry/<type>: the same-maths check once, then the flat gantry loop timed.
void flat_gantry_benchmark(benchmark::State& state, const std::string& name,
                           const std::string& type, const std::string& variant) {
  const GantryCase c = make_gantry_case(type, false, gantry_duration_s());
  const FlatGantryLoop loop = flat_gantry_loop_of(type, variant);
  if (!g_same_maths.contains(name)) {
    double worst = 0.0;
    const std::string failure = compare_flat_gantry_with_framework(c, loop, &worst);
    if (!failure.empty()) {
      state.SkipWithError(failure.c_str());
      return;
    }
    g_same_maths[name] = worst;
  }
  const FlatGantryProblem problem = flat_gantry_problem(c);
  time_flat_loop(state, [&] { return loop(problem); }, c.channel_steps(), "the flat gantry loop allocated");
}

/// Empty when every tracking error and energy of `r` is finite, else what is not.
std::string check_finite(const FlatRunResult& r, int axes) {
  for (int i = 0; i < axes; ++i) {
    const FlatAxisResult& a = r.axes[static_cast<std::size_t>(i)];
    for (const double x : {a.sum_abs_error, a.sum_sq_error, a.max_abs_error, a.energy.copper,
                           a.energy.ideal, a.energy.mechanical, a.energy.no_regen_mechanical,
                           a.energy.viscous, a.energy.coulomb, a.energy.disturbance}) {
      if (!std::isfinite(x))
        return "the stand-in loop became non-finite on axis " + std::to_string(i);
    }
  }
  return {};
}

std::map<std::string, double> g_stand_in_max_error;  // flat_nopow name -> largest max |e| [m]

/// flat/<type> (exact_powers) or flat_nopow/<type>.
void flat_benchmark(benchmark::State& state, const std::string& name, const std::string& type,
                    bool exact_powers) {
  const ClosedLoopCase c = make_case(type, false, g_duration_s);
  const FlatLoop loop = flat_loop_of(type, exact_powers);
  if (exact_powers && !g_same_maths.contains(name)) {
    double worst = 0.0;
    const std::string failure = compare_flat_with_framework(c, loop, &worst);
    if (!failure.empty()) {
      state.SkipWithError(failure.c_str());
      return;
    }
    g_same_maths[name] = worst;
  }
  if (!exact_powers && !g_stand_in_max_error.contains(name)) {
    const FlatRunResult r = loop(flat_problem(c));
    const std::string failure = check_finite(r, c.truth.axis_count());
    if (!failure.empty()) {
      state.SkipWithError(failure.c_str());
      return;
    }
    double worst = 0.0;
    for (int i = 0; i < c.truth.axis_count(); ++i) {
      worst = std::max(worst, r.axes[static_cast<std::size_t>(i)].max_abs_error);
    }
    g_stand_in_max_error[name] = worst;
  }
  const FlatProblem problem = flat_problem(c);
  time_flat_loop(state, [&] { return loop(problem); }, c.channel_steps(), "the flat loop allocated");
}

// ---------------------------------------------------------------------------------------
// The flat SIMD yardstick (simd_yardstick.h): the flat PD and ARTSM loops for 64 axis-loops
// in SIMD lanes, 32 copies of the butterfly case with gains of their own.

using feedtune_bench::kSimdLanes;
using feedtune_bench::SimdProblem;
using feedtune_bench::SimdRunResult;
using feedtune_bench::SimdMaths;
using feedtune_bench::simd_maths;

constexpr int kSimdCopies = static_cast<int>(kSimdLanes) / 2;  // lane 2k axis x, 2k + 1 axis y
// Copy k runs with kp (PD) or lam1 (ARTSM) scaled by 1 + k kSimdGainStep, so that no two lanes
// do the same work.
constexpr double kSimdGainStep = 1e-3;
// Agreement of each lane with the scalar flat loop at that lane's gains. PD tracks smoothly,
// and xsimd's tanh matches std::tanh on its arguments here: every lane reproduces the scalar
// loop bit for bit (measured over the 10 s butterfly); the bound allows ulp-level differences
// of another libm or xsimd build, not a different model.
constexpr double kSimdPdTolerance = 1e-9;
// ARTSM's default gains chatter at Ts 1e-4 s: an ulp of difference in xsimd::pow (exp(y log
// x)) against std::pow grows into a different, equally valid switching sequence, so the lanes
// agree with the scalar loop only statistically. Measured over the 32 copies, 10 s: RMS error
// within 0.15%, mean and max |e| within 0.12%, energies within 0.01% (2 s: 0.25%, 0.3%,
// 0.04%). Bounds on the RMS error and every energy term (mean and max |e| are reported):
constexpr double kSimdArtsmRmsTolerance = 0.05;
constexpr double kSimdArtsmEnergyTolerance = 0.05;

/// Does this CPU run simd_yardstick.cpp's instructions?
bool simd_cpu_supported() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}

/// The flat problem of copy `copy`: the butterfly case's with its gain scaled.
FlatProblem simd_copy(const FlatProblem& base, bool artsm, int copy) {
  FlatProblem p = base;
  const double scale = 1.0 + kSimdGainStep * copy;
  if (artsm) {
    p.smc.lam1 *= scale;
  } else {
    p.law.kp *= scale;
  }
  return p;
}

void simd_reference(const void* context, double t, feedtune_bench::SimdReference& out) {
  const PathSample s = static_cast<const Trajectory*>(context)->evaluate(t);
  for (int i = 0; i < feedtune_bench::kSimdAxes; ++i) {
    const auto a = static_cast<std::size_t>(i);
    out.position[a] = s.position[i];
    out.velocity[a] = s.velocity[i];
    out.acceleration[a] = s.acceleration[i];
  }
}

/// The 64 lanes of `base` (flat_problem() of the butterfly case): copy k on lanes 2k, 2k + 1.
std::unique_ptr<SimdProblem> simd_problem(const FlatProblem& base, bool artsm) {
  auto p = std::make_unique<SimdProblem>();
  p->reference = &simd_reference;
  p->reference_context = base.path;
  p->samples = base.samples;
  p->sample_time = base.sample_time;
  p->substeps = base.substeps;
  p->velocity_scale = base.velocity_scale;
  p->disturbance_constant = base.disturbance.constant_n;
  p->disturbance_position = base.disturbance.position_n_per_m;
  p->disturbance_velocity = base.disturbance.velocity_n_s_per_m;
  p->disturbance_acceleration = base.disturbance.acceleration_kg;
  for (int copy = 0; copy < kSimdCopies; ++copy) {
    const FlatProblem c = simd_copy(base, artsm, copy);
    for (std::size_t a = 0; a < 2; ++a) {
      const std::size_t l = 2 * static_cast<std::size_t>(copy) + a;
      p->mass[l] = c.truth[a].mass;
      p->viscous[l] = c.truth[a].viscous;
      p->coulomb[l] = c.truth[a].coulomb;
      p->nominal_mass[l] = c.nominal[a].mass;
      p->nominal_viscous[l] = c.nominal[a].viscous;
      p->nominal_coulomb[l] = c.nominal[a].coulomb;
      p->force_constant[l] = c.motors[a].force_constant;
      p->resistance[l] = c.motors[a].resistance;
      p->kp[l] = c.law.kp;
      p->kd[l] = c.law.kd;
      p->lam1[l] = c.smc.lam1;
      p->lam2[l] = c.smc.lam2;
      p->g1[l] = c.smc.g1;
      p->g2[l] = c.smc.g2;
      p->lam[l] = c.smc.lam;
      p->v_ratio[l] = c.smc.v_ratio;
      p->beta[l] = c.smc.beta;
      for (std::size_t j = 0; j < 4; ++j) {
        p->eta_i_inv[j][l] = c.smc.eta_i_inv[j];
        p->eta_p_inv[j][l] = c.smc.eta_p_inv[j];
        p->a_initial[j][l] = c.smc.a_initial[j];
      }
    }
  }
  return p;
}

/// Largest relative differences of the SIMD lanes from the scalar flat loop run at each
/// lane's gains.
struct SimdAgreement {
  double rms = 0.0;           ///< tracking-error RMS
  double mean_and_max = 0.0;  ///< mean |e| and max |e|
  double energy = 0.0;        ///< the seven energy terms
};

std::map<std::string, SimdAgreement> g_simd_agreement;  // flat_simd name -> agreement

/// Empty when every lane of `r` agrees with the scalar flat loop at its gains within the law's
/// tolerance, else what differs; `agreement` gets the measured differences.
std::string compare_simd_with_flat(const FlatProblem& base, bool artsm, const SimdRunResult& r,
                                   SimdAgreement& agreement) {
  const FlatLoop loop =
      artsm ? &flat_smc_closed_loop<true, ExactPower> : &flat_pd_closed_loop<FlatLaw::kPd>;
  const double rms_bound = artsm ? kSimdArtsmRmsTolerance : kSimdPdTolerance;
  const double energy_bound = artsm ? kSimdArtsmEnergyTolerance : kSimdPdTolerance;
  const double mean_max_bound = artsm ? std::numeric_limits<double>::infinity() : kSimdPdTolerance;
  std::string failure;
  const auto relative = [](double a, double b) {
    return std::abs(a - b) / std::max({std::abs(a), std::abs(b), 1e-300});
  };
  for (int copy = 0; copy < kSimdCopies; ++copy) {
    const FlatRunResult f = loop(simd_copy(base, artsm, copy));
    if (f.samples != r.samples) {
      return "the SIMD loop recorded " + std::to_string(r.samples) + " samples, the flat loop " +
             std::to_string(f.samples);
    }
    const double samples = f.samples;
    for (std::size_t a = 0; a < 2; ++a) {
      const std::size_t l = 2 * static_cast<std::size_t>(copy) + a;
      const FlatAxisResult& fa = f.axes[a];
      const std::string where = "lane " + std::to_string(l) + " (copy " + std::to_string(copy) +
                                ", axis " + std::to_string(a) + ") ";
      const auto check = [&](double& worst, double bound, const std::string& name, double simd,
                             double flat) {
        const double rel = relative(simd, flat);
        if (rel > worst) worst = rel;
        if (rel > bound && failure.empty()) {
          failure = "flat_simd differs from the flat loop: " + where + name +
                    " relative difference " + fmt::format("{:.3g}", rel) + " > " +
                    fmt::format("{:.3g}", bound);
        }
      };
      check(agreement.rms, rms_bound, "rms e", std::sqrt(r.sum_sq_error[l] / samples),
            std::sqrt(fa.sum_sq_error / samples));
      check(agreement.mean_and_max, mean_max_bound, "mean |e|", r.sum_abs_error[l] / samples,
            fa.sum_abs_error / samples);
      check(agreement.mean_and_max, mean_max_bound, "max |e|", r.max_abs_error[l],
            fa.max_abs_error);
      const AxisEnergy& e = fa.energy;
      check(agreement.energy, energy_bound, "copper", r.copper[l], e.copper);
      check(agreement.energy, energy_bound, "ideal", r.ideal[l], e.ideal);
      check(agreement.energy, energy_bound, "mechanical", r.mechanical[l], e.mechanical);
      check(agreement.energy, energy_bound, "no-regen mechanical", r.no_regen_mechanical[l],
            e.no_regen_mechanical);
      check(agreement.energy, energy_bound, "viscous", r.viscous[l], e.viscous);
      check(agreement.energy, energy_bound, "coulomb", r.coulomb[l], e.coulomb);
      check(agreement.energy, energy_bound, "disturbance", r.disturbance[l], e.disturbance);
    }
  }
  return failure;
}

/// flat_simd/pd and flat_simd/artsm: the agreement check once, then the 64-lane loop timed.
void flat_simd_benchmark(benchmark::State& state, const std::string& name,
                         const std::string& type) {
  if (!simd_cpu_supported()) {
    state.SkipWithError("this CPU lacks AVX2 or FMA, which simd_yardstick.cpp is built for");
    return;
  }
  const bool artsm = type == "artsm";
  const ClosedLoopCase c = make_case(type, false, g_duration_s);
  const FlatProblem base = flat_problem(c);
  const std::unique_ptr<SimdProblem> problem = simd_problem(base, artsm);
  const auto result = std::make_unique<SimdRunResult>();
  const auto run =
      artsm ? &feedtune_bench::simd_artsm_closed_loop : &feedtune_bench::simd_pd_closed_loop;
  if (!g_simd_agreement.contains(name)) {
    run(*problem, *result);
    SimdAgreement agreement;
    const std::string failure = compare_simd_with_flat(base, artsm, *result, agreement);
    if (!failure.empty()) {
      state.SkipWithError(failure.c_str());
      return;
    }
    g_simd_agreement[name] = agreement;
  }
  const double channel_steps = static_cast<double>(c.samples()) * static_cast<double>(kSimdLanes);
  time_flat_loop(
      state,
      [&] {
        run(*problem, *result);
        return result->sum_sq_error[0];
      },
      channel_steps, "the flat SIMD loop allocated");
}

/// maths/<library>_<function>: the cost per argument of pow(x, 0.9) over |x| in [1e-9, 1e-3]
/// (the sliding-mode laws' sig(e)^g) and of tanh(x) over x in [-30, 30] (the friction's
/// tanh(v / v_s) near reversals, half of it saturated), with the C library (libm_) and with
/// xsimd's AVX2 + FMA vector maths (xsimd_): what lanes can gain on their transcendentals.
void maths_benchmark(benchmark::State& state, bool vector, SimdMaths function) {
  if (vector && !simd_cpu_supported()) {
    state.SkipWithError("this CPU lacks AVX2 or FMA, which simd_yardstick.cpp is built for");
    return;
  }
  constexpr std::size_t kArguments = 4096;
  std::vector<double> x(kArguments), out(kArguments);
  for (std::size_t i = 0; i < kArguments; ++i) {
    const double u = static_cast<double>(i) / kArguments;
    x[i] = function == SimdMaths::kPow ? std::pow(10.0, -9.0 + 6.0 * u) : -30.0 + 60.0 * u;
  }
  std::mt19937_64 engine(3);
  std::shuffle(x.begin(), x.end(), engine);
  for (auto _ : state) {
    if (vector) {
      simd_maths(function, x.data(), 0.9, out.data(), kArguments);
    } else if (function == SimdMaths::kPow) {
      for (std::size_t i = 0; i < kArguments; ++i) out[i] = std::pow(x[i], 0.9);
    } else {
      for (std::size_t i = 0; i < kArguments; ++i) out[i] = std::tanh(x[i]);
    }
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  // The counter the summary reads for every benchmark; here it is the time per argument.
  state.counters["time_per_channel_step"] = benchmark::Counter(
      static_cast<double>(kArguments), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// ---------------------------------------------------------------------------------------
// The contour metric alone, over a recorded run

/// A closed-loop run's contour points and reference samples, recorded once.
struct RecordedRun {
  TrajectoryPtr path;
  std::vector<double> times;
  std::vector<PathSample> references;
  std::vector<Eigen::Vector2d> points;
  ContourErrorOptions options;
  double channel_steps = 0.0;  ///< samples x axes (the unit of the other benchmarks)
  std::string failure;
};

/// The controller whose run the contour benchmarks replay: the proposed law.
constexpr const char* kContourRunController = "artsm";

const RecordedRun& recorded_run() {
  static const RecordedRun run = [] {
    RecordedRun r;
    ClosedLoopCase c = make_case(kContourRunController, true, g_duration_s);
    c.options.log_every = 1;
    const SimulationSummary s = c.run();
    if (s.status != RunStatus::kCompleted) {
      r.failure = "simulate() stopped early: " + s.reason;
      return r;
    }
    const auto column = [&](const std::string& name) {
      return static_cast<std::size_t>(std::find(s.log.columns.begin(), s.log.columns.end(), name) -
                                      s.log.columns.begin());
    };
    const std::size_t width = s.log.columns.size(), t = column("t"), x = column("pos_x"),
                      y = column("pos_y");
    r.path = c.path;
    r.options = c.options.metrics.contour_search;
    for (std::int64_t row = 0; row < s.log.rows(); ++row) {
      const double* v = s.log.values.data() + static_cast<std::size_t>(row) * width;
      r.times.push_back(v[t]);
      r.references.push_back(c.path->evaluate(v[t]));
      r.points.emplace_back(v[x], v[y]);
    }
    r.channel_steps = static_cast<double>(r.times.size()) * c.truth.axis_count();
    return r;
  }();
  return run;
}

/// contour/exact (tracked false) or contour/tracked: one iteration replays the whole run.
void contour_benchmark(benchmark::State& state, bool tracked) {
  const RecordedRun& r = recorded_run();
  if (!r.failure.empty()) {
    state.SkipWithError(r.failure.c_str());
    return;
  }
  const Trajectory& path = *r.path;
  const std::size_t n = r.times.size();
  const long long allocations = time_runs(state, [&] {
    double sum = 0.0;
    if (tracked) {
      ContourTracker tracker(path, r.options);
      for (std::size_t k = 0; k < n; ++k) {
        sum += tracker.next(r.points[k], r.times[k], r.references[k]).signed_distance;
      }
    } else {
      for (std::size_t k = 0; k < n; ++k) {
        sum += contour_error(path, r.points[k], std::clamp(r.times[k], 0.0, path.duration()),
                             r.options)
                   .signed_distance;
      }
    }
    return sum;
  });
  if (allocations != 0) {
    state.SkipWithError("the contour metric allocated");
    return;
  }
  set_counters(state, r.channel_steps, allocations);
}

// ---------------------------------------------------------------------------------------
// Reporting: the console table as usual, and the per-axis-step times kept for the summary.

struct Measured {
  std::vector<double> repetitions;  ///< time per axis-step of each repetition [s]
  double median = -1.0;             ///< the median aggregate, when reported [s]
  std::string error;
  double best() const {
    if (median >= 0.0) return median;
    if (repetitions.empty()) return -1.0;
    std::vector<double> r = repetitions;
    std::sort(r.begin(), r.end());
    const std::size_t m = r.size() / 2;
    return r.size() % 2 == 1 ? r[m] : 0.5 * (r[m - 1] + r[m]);
  }
  double minimum() const {
    return repetitions.empty() ? -1.0 : *std::min_element(repetitions.begin(), repetitions.end());
  }
};

class CollectingReporter final : public benchmark::ConsoleReporter {
 public:
  CollectingReporter() : ConsoleReporter(OO_Tabular) {}

  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      Measured& m = measured_[run.run_name.function_name];
      if (run.error_occurred) {
        m.error = run.error_message;
        continue;
      }
      const auto counter = run.counters.find("time_per_channel_step");
      if (counter == run.counters.end()) continue;
      if (run.run_type == Run::RT_Iteration) {
        m.repetitions.push_back(counter->second.value);
      } else if (run.aggregate_name == "median") {
        m.median = counter->second.value;
      }
    }
  }

  const std::map<std::string, Measured>& measured() const { return measured_; }

 private:
  std::map<std::string, Measured> measured_;
};

constexpr double kTargetRatio = 1.3;  // the bound on framework / flat
constexpr double kContourTargetNs = 30.0;
constexpr double kLockstepTargetRatio = 1.5;  // the bound on lockstep / flat_simd  // the
                                              // issue's bound on the contour error per axis-step

/// Prints medians, ratios and allocation counts; returns false if a benchmark failed.
bool print_summary(const std::map<std::string, Measured>& measured) {
  bool ok = true;
  std::printf(
      "\n== closed-loop cost per channel-step, CPU time (median over the repetitions; min "
      "in brackets)\n   feed drive (flat/, flat_nopow/, framework/<type>): butterfly "
      "%.3g s, Ts %.3g s, %d RK4 sub-steps, per axis-step\n   gantry (flat_gantry/, "
      "framework/gantry_<type>): paper 001 circle %.3g s, Ts %.3g s, %d RK4 sub-steps, "
      "per carriage-step\n",
      g_duration_s, kSampleTime, kSubsteps, gantry_duration_s(), kGantrySampleTime,
      kGantrySubsteps);
  const auto ns = [](double seconds) { return seconds * 1e9; };
  for (const auto& [name, m] : measured) {
    if (!m.error.empty()) {
      std::printf("  %-26s FAILED: %s\n", name.c_str(), m.error.c_str());
      ok = false;
      continue;
    }
    std::printf("  %-26s %8.1f ns  (%.1f)  over %zu repetition(s)\n", name.c_str(), ns(m.best()),
                ns(m.minimum()), m.repetitions.size());
  }
  const auto get = [&](const std::string& name) -> const Measured* {
    const auto it = measured.find(name);
    return it == measured.end() || !it->second.error.empty() || it->second.best() <= 0.0
               ? nullptr
               : &it->second;
  };
  for (const bool gantry : {false, true}) {
    std::printf(gantry ? "== gantry (per carriage-step): framework/gantry_<type> / yardstick\n"
                       : "== feed drive (per axis-step): framework/<type> / yardstick\n");
    for (const std::string& type : controller_types()) {
      const std::string label = gantry ? "gantry_" + type : type;
      const Yardstick yard = yardstick_of(type, gantry);
      const Measured* framework = get("framework/" + label);
      const Measured* flat = get(yard.flat);
      const Measured* contour = get("framework_contour/" + label);
      if (framework && flat) {
        const double ratio = framework->best() / flat->best();
        std::printf("  framework/flat (%s) vs %s: %.3f (min-based %.3f), target <= %.2f: %s\n",
                    label.c_str(), yard.flat.c_str(), ratio, framework->minimum() / flat->minimum(),
                    kTargetRatio, ratio <= kTargetRatio ? "met" : "NOT met");
        const Measured* law = get("flat/" + type);
        const Measured* pd = get("flat/pd");
        if (yard.law_offset && law && pd) {
          const double adjusted = flat->best() + (law->best() - pd->best());
          const double ratio_adjusted = framework->best() / adjusted;
          std::printf(
              "    with the law's extra cost (flat/%s - flat/pd = %.1f ns) added to the "
              "yardstick: %.3f, target <= %.2f: %s\n",
              type.c_str(), ns(law->best() - pd->best()), ratio_adjusted, kTargetRatio,
              ratio_adjusted <= kTargetRatio ? "met" : "NOT met");
        }
      } else if (framework) {
        std::printf("  framework/flat (%s): yardstick %s not measured\n", label.c_str(),
                    yard.flat.c_str());
      }
      const Measured* own_flat = gantry ? nullptr : get("flat/" + type);
      const Measured* stand_in = gantry ? nullptr : get("flat_nopow/" + type);
      if (own_flat && stand_in) {
        const double powers = own_flat->best() - stand_in->best();
        const double powers_min = own_flat->minimum() - stand_in->minimum();
        std::printf(
            "  fractional powers (%s): %.1f ns per axis-step (%.1f%% of the flat SMC loop); "
            "min-based %.1f ns (%.1f%%)\n",
            type.c_str(), ns(powers), 100.0 * powers / own_flat->best(), ns(powers_min),
            100.0 * powers_min / own_flat->minimum());
      }
      if (framework && contour) {
        const double extra = contour->best() - framework->best();
        const int channels = gantry ? kGantryChannels : paper000_feed_drive().axis_count();
        std::printf(
            "  exact contour error (%s): +%.1f ns per channel-step (+%.1f ns per sample), "
            "%.2fx the run without it\n",
            label.c_str(), ns(extra), ns(extra) * channels, contour->best() / framework->best());
      }
    }
  }
  if (const Measured* framework = get("framework/gantry_gismc"), *flat = get("flat_gantry/gismc");
      framework && flat) {
    std::printf(
        "== framework/gantry_gismc - flat_gantry/gismc = %.1f ns per carriage-step, of which\n",
        ns(framework->best() - flat->best()));
    for (const std::string& variant : kFlatGantryVariants) {
      if (const Measured* v = get("flat_gantry_" + variant + "/gismc")) {
        std::printf(
            "  %-14s +%.1f ns (flat_gantry_%s/gismc - flat_gantry/gismc); framework / it = "
            "%.3f\n",
            variant.c_str(), ns(v->best() - flat->best()), variant.c_str(),
            framework->best() / v->best());
      }
    }
    if (const Measured* both = get("flat_gantry_both/gismc")) {
      std::printf(
          "  the engine     +%.1f ns (framework/gantry_gismc - flat_gantry_both/gismc: "
          "simulator.cpp's loop: virtual calls, sensors, metrics, references, checks)\n",
          ns(framework->best() - both->best()));
    }
  }
  std::printf(
      "== flat SIMD yardstick (per axis-step, %zu lanes in xsimd AVX2 batches): flat / flat_simd "
      "is the SIMD gain, framework / flat_simd the distance of simulate() from it (lockstep "
      "target <= %.2f)\n",
      kSimdLanes, kLockstepTargetRatio);
  for (const std::string type : {"pd", "artsm"}) {
    const Measured* simd = get("flat_simd/" + type);
    if (!simd) continue;
    std::printf("  flat_simd/%-6s %6.1f ns", type.c_str(), ns(simd->best()));
    if (const Measured* flat = get("flat/" + type)) {
      std::printf("   flat / flat_simd %.2f (min-based %.2f)", flat->best() / simd->best(),
                  flat->minimum() / simd->minimum());
    }
    if (const Measured* framework = get("framework/" + type)) {
      const double ratio = framework->best() / simd->best();
      std::printf("   framework / flat_simd %.2f (min-based %.2f): %s", ratio,
                  framework->minimum() / simd->minimum(),
                  ratio <= kLockstepTargetRatio ? "met" : "NOT met");
    }
    std::printf("\n");
  }
  for (const std::string function : {"pow", "tanh"}) {
    const Measured* libm = get("maths/libm_" + function);
    const Measured* vector = get("maths/xsimd_" + function);
    if (libm && vector) {
      std::printf("  %s per argument: C library %.2f ns, xsimd AVX2 + FMA %.2f ns (%.2fx)\n",
                  function.c_str(), ns(libm->best()), ns(vector->best()), libm->best() / vector->best());
    }
  }
  for (const auto& [name, a] : g_simd_agreement) {
    std::printf(
        "  %s agrees with the scalar flat loop at each lane's gains: largest relative "
        "difference rms e %.3g, mean/max |e| %.3g, energies %.3g\n",
        name.c_str(), a.rms, a.mean_and_max, a.energy);
  }
  for (const auto& [name, worst] : g_same_maths) {
    std::printf("  %s reproduces simulate(): largest relative difference %.3g\n", name.c_str(),
                worst);
  }
  for (const auto& [name, worst] : g_stand_in_max_error) {
    std::printf("  %s (stand-in law, not simulate()'s) stays finite: max |e| %.3g m\n",
                name.c_str(), worst);
  }
  std::printf("== allocations of one simulate() run (%.3g s vs %.3g s of samples)\n", kShortRunS,
              kLongRunS);
  for (const auto& [name, check] : g_allocation_checks) {
    const char* verdict = check.short_run != check.long_run
                              ? "GROWS with the samples: allocates per step"
                          : check.failure.empty() ? "constant, nothing allocated per step"
                                                  : check.failure.c_str();
    std::printf("  %-26s %lld vs %lld: %s\n", name.c_str(), check.short_run, check.long_run,
                verdict);
  }
  if (const Measured* exact = get("contour/exact"), *tracked = get("contour/tracked");
      exact && tracked) {
    const RecordedRun& r = recorded_run();
    ContourTracker tracker(*r.path, r.options);
    double worst = 0.0;
    for (std::size_t k = 0; k < r.times.size(); ++k) {
      const double t = std::clamp(r.times[k], 0.0, r.path->duration());
      worst = std::max(
          worst, std::abs(tracker.next(r.points[k], r.times[k], r.references[k]).signed_distance -
                          contour_error(*r.path, r.points[k], t, r.options).signed_distance));
    }
    const ContourTrackerStats& st = tracker.stats();
    const double samples = static_cast<double>(st.samples);
    std::printf(
        "== contour metric alone over a recorded %s run (%zu samples): exact %.1f ns, tracked "
        "%.1f ns per axis-step, exact / tracked = %.2f; tracked target <= %.0f ns: %s\n"
        "   tracked: %.1f%% of the samples from the reference samples alone, %.1f%% refined, "
        "%.2f%% exact search; %.1f%% certified by the contraction bound; %.3f path evaluations "
        "per sample; max |tracked - exact| %.3g m\n",
        kContourRunController, r.times.size(), ns(exact->best()), ns(tracked->best()),
        exact->best() / tracked->best(), kContourTargetNs,
        ns(tracked->best()) <= kContourTargetNs ? "met" : "NOT met",
        100.0 * static_cast<double>(st.modelled) / samples,
        100.0 * static_cast<double>(st.refined) / samples,
        100.0 * static_cast<double>(st.exact) / samples,
        100.0 * static_cast<double>(st.certified) / samples,
        static_cast<double>(st.evaluations) / samples, worst);
  }
  return ok;
}

/// CPU seconds all cores have been busy since boot (/proc/stat, idle and iowait excluded);
/// negative when unreadable.
double machine_busy_s() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  long long field = 0, busy = 0;
  if (!(in >> cpu) || cpu != "cpu") return -1.0;
  // user nice system idle iowait irq softirq steal
  for (int i = 0; i < 8 && (in >> field); ++i) {
    if (i != 3 && i != 4) busy += field;
  }
  return static_cast<double>(busy) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

/// CPU seconds this process has used.
double own_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

/// Takes --duration_s=<s> out of argv; false on a bad value.
bool parse_own_flags(int* argc, char** argv) {
  constexpr std::string_view kDuration = "--duration_s=";
  int kept = 1;
  for (int i = 1; i < *argc; ++i) {
    const std::string_view arg(argv[i]);
    if (arg.starts_with(kDuration)) {
      char* end = nullptr;
      const std::string value(arg.substr(kDuration.size()));
      g_duration_s = std::strtod(value.c_str(), &end);
      if (value.empty() || *end != '\0' || !(g_duration_s > 0.0) || !std::isfinite(g_duration_s)) {
        std::fprintf(stderr, "--duration_s must be a positive number of seconds, got '%s'\n",
                     value.c_str());
        return false;
      }
    } else {
      argv[kept++] = argv[i];
    }
  }
  *argc = kept;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (!parse_own_flags(&argc, argv)) return 2;
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;

  benchmark::AddCustomContext("feedtune_git_revision", FEEDTUNE_GIT_REVISION);
  benchmark::AddCustomContext("feedtune_build_type", FEEDTUNE_BUILD_TYPE);
  benchmark::AddCustomContext("case",
                              "butterfly, paper000 drive and disturbance (reference), "
                              "ideal sensors");
  benchmark::AddCustomContext("duration_s", std::to_string(g_duration_s));
  benchmark::AddCustomContext("sample_time_s", std::to_string(kSampleTime));
  benchmark::AddCustomContext("substeps", std::to_string(kSubsteps));

  benchmark::AddCustomContext("gantry_case",
                              "paper001 circle (R 20 mm, 1 Hz, 0.25 s ramp-in), "
                              "default gantry, no disturbance, ideal sensors");
  benchmark::AddCustomContext("gantry_duration_s", std::to_string(gantry_duration_s()));
  benchmark::AddCustomContext("gantry_sample_time_s", std::to_string(kGantrySampleTime));
  benchmark::AddCustomContext("gantry_substeps", std::to_string(kGantrySubsteps));

  const std::vector<std::string> registered = controller_types();
  const auto is_registered = [&](const std::string& type) {
    return std::find(registered.begin(), registered.end(), type) != registered.end();
  };
  for (const std::string& type : kFlatControllers) {
    if (!is_registered(type)) continue;
    for (const bool exact_powers : {true, false}) {
      // PD and C1 have no fractional powers.
      if (!exact_powers && type != "so_rtsm" && type != "artsm") continue;
      const std::string name = (exact_powers ? "flat/" : "flat_nopow/") + type;
      benchmark::RegisterBenchmark(name.c_str(), [name, type, exact_powers](benchmark::State& s) {
        flat_benchmark(s, name, type, exact_powers);
      })->Unit(benchmark::kMillisecond);
    }
  }
  for (const std::string& type : kFlatGantryControllers) {
    if (!is_registered(type)) continue;
    std::vector<std::string> variants = {""};
    if (type == "gismc")
      variants.insert(variants.end(), kFlatGantryVariants.begin(), kFlatGantryVariants.end());
    for (const std::string& variant : variants) {
      const std::string name = "flat_gantry" + (variant.empty() ? "" : "_" + variant) + "/" + type;
      benchmark::RegisterBenchmark(name.c_str(), [name, type, variant](benchmark::State& s) {
        flat_gantry_benchmark(s, name, type, variant);
      })->Unit(benchmark::kMillisecond);
    }
  }
  const auto has = [](const std::vector<std::string>& list, const std::string& type) {
    return std::find(list.begin(), list.end(), type) != list.end();
  };
  for (const std::string& type : registered) {
    for (const bool gantry : {false, true}) {
      // The contour variants for the types with a flat loop of their own.
      for (const bool contour : {false, true}) {
        if (contour && !has(kContourControllers, type)) continue;
        if (contour && gantry && !has(kFlatGantryControllers, type)) continue;
        const std::string name = std::string(contour ? "framework_contour/" : "framework/") +
                                 (gantry ? "gantry_" : "") + type;
        if (gantry) {
          benchmark::RegisterBenchmark(name.c_str(), [name, type, contour](benchmark::State& s) {
            framework_benchmark(s, name, type, contour, gantry_duration_s(), make_gantry_case);
          })->Unit(benchmark::kMillisecond);
        } else {
          benchmark::RegisterBenchmark(name.c_str(), [name, type, contour](benchmark::State& s) {
            framework_benchmark(s, name, type, contour, g_duration_s, make_case);
          })->Unit(benchmark::kMillisecond);
        }
      }
    }
  }

  for (const bool tracked : {false, true}) {
    benchmark::RegisterBenchmark(tracked ? "contour/tracked" : "contour/exact",
                                 [tracked](benchmark::State& s) { contour_benchmark(s, tracked); })
        ->Unit(benchmark::kMillisecond);
  }

  for (const std::string type : {"pd", "artsm"}) {
    const std::string name = "flat_simd/" + type;
    benchmark::RegisterBenchmark(name.c_str(), [name, type](benchmark::State& s) {
      flat_simd_benchmark(s, name, type);
    })->Unit(benchmark::kMillisecond);
  }

  for (const bool vector : {false, true}) {
    for (const SimdMaths function : {SimdMaths::kPow, SimdMaths::kTanh}) {
      const std::string name = std::string("maths/") + (vector ? "xsimd_" : "libm_") +
                               (function == SimdMaths::kPow ? "pow" : "tanh");
      benchmark::RegisterBenchmark(name.c_str(), [vector, function](benchmark::State& s) {
        maths_benchmark(s, vector, function);
      });
    }
  }

  CollectingReporter reporter;
  const double busy_before = machine_busy_s(), own_before = own_cpu_s();
  const auto wall_before = std::chrono::steady_clock::now();
  benchmark::RunSpecifiedBenchmarks(&reporter);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_before).count();
  const double foreign =
      std::max(0.0, (machine_busy_s() - busy_before) - (own_cpu_s() - own_before)) / wall;
  const bool ok = print_summary(reporter.measured());
  if (busy_before >= 0.0) {
    // Near 0 on a quiet machine; the benchmark itself is single-threaded.
    std::printf(
        "== other processes took %.2f of a core on average during the %.0f s of "
        "benchmarks%s\n",
        foreign, wall, foreign > 0.1 ? ": the machine was NOT quiet, numbers suspect" : "");
  }
  benchmark::Shutdown();
  return ok ? 0 : 1;
}
