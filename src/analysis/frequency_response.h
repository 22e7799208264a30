#pragma once
// Frequency response of a channel's closed loop, two ways that must agree for linear loops:
//
//   measured  on the simulated sampled-data loop, nonlinear plant and all: a multisine force
//             (Schroeder phases, harmonics of one period of N samples) is added to the
//             channel's command before the delay and the limit, around an operating point
//             (every channel at a constant velocity, past Coulomb friction; or at rest), and
//             the steady-state periods give, at each excited line, the process sensitivity
//             PS = position / added force, S = applied force / added force (times z^delay),
//             T = 1 - S and L = T / S. It works for every controller: for the sliding-mode
//             ones it is a describing function at the stated amplitude.
//   analytic  for PD and PID (with feedforward, which L does not see) on the plant linearised
//             at the operating point, in discrete time: the plant's exact zero-order-hold
//             discretisation (the matrix exponential of [[A, B], [0, 0]] Ts), the computation
//             delay z^-1 when on, and each channel's sensor: ideal (the true velocity),
//             realistic (the encoder's backward difference through its first-order low-pass)
//             or observer (sim/sensor.h's correction and prediction, its nominal friction
//             linearised at the operating velocity; encoder quantisation is not modelled).
//             The feed drive's axis is m q'' + (c + L f'(v0)) q' = force, one channel; the
//             gantry is linearised about every carriage moving at v0 from the path position
//             p0 (plant/gantry_plant.h, linearise_gantry: M(q0), the carriage friction's slope,
//             the flexure, the Coriolis vector's q'-Jacobian, the outputs x = J q), three
//             coupled channels with one controller per carriage.
//
// The state map of the whole loop over one sample gives the closed-loop poles (its
// eigenvalues). A channel's L is the loop broken at that channel's command with every other
// channel closed (the MIMO "loop-at-a-time" L, and so its margins): what the measured S of an
// excitation on that one channel gives, S = 1 / (1 + L). On the feed drive, whose axes are
// decoupled, it is the axis's own loop; on the gantry the other carriages' loops and the
// flexure are inside it. Margins of one loop at a time do not bound simultaneous changes of
// several carriages' gains.

#include "sim/scenario.h"

#include <Eigen/Core>

#include <complex>
#include <limits>
#include <string>
#include <vector>

namespace feedtune {

using Complex = std::complex<double>;

struct LoopResponse {
  std::vector<double> frequency_hz;
  std::vector<Complex> process_sensitivity;  ///< PS: position per force added to the command [m/N]
  std::vector<Complex> sensitivity;          ///< S = 1 / (1 + L)
  std::vector<Complex> complementary;        ///< T = L / (1 + L)
  std::vector<Complex> open_loop;            ///< L
};

/// Stability margins read off a frequency response (frequencies increasing).
struct LoopMargins {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  /// -20 log10 |L| where the phase of L crosses -180 degrees with |L| < 1: how far the gain may
  /// rise (the lowest over such crossings); infinite when there is none within the response.
  double gain_margin_db = kInf;
  double phase_crossover_hz = kNaN;
  /// 20 log10 |L| where the phase crosses -180 degrees with |L| > 1 (an integrator's low
  /// frequencies): how far the gain may fall; infinite when there is none.
  double gain_reduction_margin_db = kInf;
  double reduction_crossover_hz = kNaN;
  /// 180 + angle L where |L| crosses 1 (the lowest over crossings); infinite when it never does.
  double phase_margin_deg = kInf;
  double gain_crossover_hz = kNaN;
  /// min |1 + L| = 1 / max |S| over the response, and where.
  double modulus_margin = kNaN;
  double modulus_frequency_hz = kNaN;
  /// The lowest frequency where |T| falls below 1/sqrt(2) (-3 dB); NaN if it never does.
  double bandwidth_hz = kNaN;
};

/// Margins of `open_loop` (and the bandwidth of `complementary`) at the response's frequencies,
/// crossings located by linear interpolation in log frequency between neighbouring points.
LoopMargins loop_margins(const LoopResponse& response);

/// The response from L alone: S, T and, with `plant` (position per command force, same
/// frequencies), PS = plant x S. Without it, PS is left empty.
LoopResponse response_from_open_loop(std::vector<double> frequency_hz,
                                     std::vector<Complex> open_loop,
                                     const std::vector<Complex>& plant = {});

struct AnalyticResponse {
  bool available = false;
  std::string reason;  ///< why not, when not available
  LoopResponse response;
  /// The largest |pole| of the linearised closed loop (regulating to zero); stable below 1.
  /// Margins read off an unstable loop's response mean nothing.
  double spectral_radius = LoopMargins::kNaN;
  bool closed_loop_stable = false;
};

/// The analytic response of `channel` under `controller` on the scenario's true plant at the
/// operating velocity `velocity_m_s` (module comment); the gantry is linearised at the path
/// position `position_m` (both coordinates; operating_position_m gives the measurement's).
/// Not available (with the reason) for other controllers than PD and PID, or sign-shaped
/// friction at rest.
AnalyticResponse analytic_response(const Scenario& scenario, const Controller& controller,
                                   int channel, double velocity_m_s,
                                   const std::vector<double>& frequency_hz,
                                   double position_m = 0.0);

/// L(z) of the analytic model at any complex z (its poles and zeros are checked against the
/// closed-loop poles in tests). Throws std::invalid_argument where the model does not apply.
Complex analytic_open_loop_at(const Scenario& scenario, const Controller& controller, int channel,
                              double velocity_m_s, Complex z, double position_m = 0.0);
/// det(I + L(z)) of the analytic model at any complex z, L the loop transfer matrix broken at
/// every channel's command (one channel on the feed drive, where it is 1 + L): the return
/// difference, zero at each closed-loop pole that no open-loop pole cancels. Throws
/// std::invalid_argument where the model does not apply.
Complex analytic_return_difference_at(const Scenario& scenario, const Controller& controller,
                                      double velocity_m_s, Complex z, double position_m = 0.0);
/// The closed-loop poles of the analytic model: the eigenvalues of its one-sample state map
/// (the plant's positions and velocities, each channel's sensor states, integral and delayed
/// force), with `channel`'s gains (kp, kd, ki) scaled by `channel_gain_scale` and the other
/// channels' as they are: stability is lost at the scale its loop-at-a-time gain margin gives.
/// Throws std::invalid_argument where the model does not apply.
std::vector<Complex> analytic_closed_loop_poles(const Scenario& scenario,
                                                const Controller& controller, int channel,
                                                double velocity_m_s, double position_m = 0.0,
                                                double channel_gain_scale = 1.0);

/// The peak of |S| over frequency (1 mHz to Nyquist), the inverse of the modulus margin:
/// 20 log10 max|S| = -20 log10 min|1 + L|. The textbook robustness bound, modulus margin at
/// least 0.5, is a peak of at most 6.02 dB.
struct SensitivityPeak {
  bool available = false;
  std::string reason;  ///< why not available, or why infinite
  bool closed_loop_stable = false;
  double peak_db = LoopMargins::kNaN;       ///< +inf when the closed loop is unstable
  double frequency_hz = LoopMargins::kNaN;  ///< where the peak is
};
SensitivityPeak sensitivity_peak(const Scenario& scenario, const Controller& controller,
                                 int channel, double velocity_m_s, double position_m = 0.0);

/// The standard learning law's trial-to-trial map on the analytic loop (sim/learning.h;
/// Bristow, Tharayil and Alleyne 2006). With G the measured position per reference offset
/// (feedforward and feedback, the loop of analytic_response), Q the zero-phase filter and the
/// lead z^lead, the error of trial k + 1 is
///   e_{k+1} = (1 - Q) e_1 + Q (1 - gamma z^lead G) e_k,
/// so each frequency's error shrinks by `factor` = Q (1 - gamma z^lead G) per trial, the
/// learning converges monotonically where |factor| < 1 at every frequency, and what it cannot
/// remove is the (1 - Q) share of the first trial's error, about (1 - Q) / (1 - factor) of it.
/// The trial's ends (the lead's repeated last samples, the filter's padding) are not modelled.
/// Every channel learns with the same law at once, so on the gantry G is a matrix (an offset
/// on one carriage moves the others): `factor` is the channel's own entry of
/// Q (I - gamma z^lead G), and monotonic convergence of the error vector is its largest
/// singular value below 1 (`coupled_max_factor`).
struct LearningResponse {
  bool available = false;
  std::string reason;  ///< why not: no learning, another law, or no analytic loop
  std::vector<double> frequency_hz;
  std::vector<Complex> factor;  ///< Q (1 - gamma z^lead G)
  /// Per frequency, the joint map Q (I - gamma z^lead G) of every channel's error line
  /// (channels x channels; `factor` is its (channel, channel) entry).
  std::vector<Eigen::MatrixXcd> map;
  std::vector<double> residual;           ///< 1 - Q
  double max_factor = LoopMargins::kNaN;  ///< the largest |factor| over the frequencies
  double max_factor_hz = LoopMargins::kNaN;
  /// The largest singular value of the channels' joint map Q (I - gamma z^lead G), G the
  /// positions per every channel's offset, over the frequencies: every channel learns at once,
  /// and on the gantry an offset of one carriage moves the others. max_factor on one channel.
  double coupled_max_factor = LoopMargins::kNaN;
  bool monotonic = false;  ///< coupled_max_factor < 1: the error vector shrinks every trial
};
LearningResponse learning_response(const Scenario& scenario, const ScenarioController& controller,
                                   int channel, double velocity_m_s,
                                   const std::vector<double>& frequency_hz,
                                   double position_m = 0.0);

/// Writes each channel's sensitivity peak into the run's metrics (the headline and every trial)
/// when the analytic model applies to the controller (PD, PID), linearised at the frequency
/// command's default operating point (ExcitationOptions' velocity, operating_position_m). The
/// batch engine and `simulate` call it, so every results record carries the figure.
void add_loop_figures(const Scenario& scenario, const ScenarioController& controller,
                      ScenarioRun& run);

struct ExcitationOptions {
  double amplitude_n = 20.0;   ///< RMS of the multisine [N]
  double velocity_m_s = 0.01;  ///< operating point: every channel's constant velocity (0: at rest)
  int period_samples = 1 << 14;  ///< N: one period of the multisine; lines are its harmonics
  int settle_periods = 1;        ///< simulated before the analysis (transients)
  int periods = 2;               ///< analysed (averaged)
  int lines = 40;                ///< excited harmonics, log-spaced (fewer when they coincide)
  double min_hz = 1.0;
  double max_hz = 0.0;  ///< 0: 40% of the sample rate
};

struct MeasuredResponse {
  LoopResponse response;
  RunStatus status = RunStatus::kCompleted;
  std::string reason;             ///< of a run that did not complete; or why the result is doubtful
  double min_velocity_m_s = 0.0;  ///< of the excited channel over the analysed periods
  double max_velocity_m_s = 0.0;
  /// The excited channel's velocity changed sign in the analysed periods while the operating
  /// point is a motion: Coulomb friction was crossed and the response is not the linear one.
  bool reversed = false;
  double max_applied_force_n = 0.0;
  bool saturated = false;  ///< the force limit clipped the command
};

/// The path position [m] (both coordinates) at the middle of the analysed periods: where the
/// measurement's constant-velocity reference, starting at 0, has the machine while it is
/// measured, and so where the analytic model of the gantry is linearised to compare with it.
double operating_position_m(const ExcitationOptions& options, double sample_time_s);

/// The excitation's harmonics (indices into one period) for the options and sample time.
std::vector<int> excitation_harmonics(const ExcitationOptions& options, double sample_time_s);

/// Measures `channel`'s response under `controller` (module comment) on the scenario's true
/// plant, without its disturbances (they are not part of the loop). Throws InputError-free
/// std::invalid_argument on options that cannot be simulated.
MeasuredResponse measure_response(const Scenario& scenario, const ScenarioController& controller,
                                  int channel, const ExcitationOptions& options);

}  // namespace feedtune
