#pragma once
// Run metrics (definitions: results/README.md): tracking, contour, energy, convergence,
// chattering, spectra, step figures (point-to-point trajectories), ballbar view (circles).
//
// MetricsRecorder is fed by the simulator at every sample and finished once; it keeps
// preallocated buffers only (no allocation per sample).

#include "metrics/contour_error.h"
#include "metrics/spectrum.h"
#include "plant/plant.h"
#include "trajectory/trajectory.h"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace feedtune {

struct MetricsOptions {
  bool contour = true;  ///< compute contour errors (needs a planar plant)
  ContourErrorOptions contour_search;
  /// Convergence band = factor (default 2) x (largest |e| over the final steady_state_fraction of the
  /// run). The convergence time is the first sample time after which |e| stays inside the
  /// band; 0 if it never leaves it.
  double convergence_band_factor = 2.0;
  double steady_state_fraction = 0.5;
  /// Chattering: high-frequency control energy = integral of (tau - lowpass(tau))^2 dt with a
  /// first-order low-pass at this cutoff [Hz].
  /// The same cutoff bounds the chattering band of the force PSD (chatter_band_power_n2).
  double chatter_cutoff_hz = 200.0;
  /// Keep the run's PSDs (RunMetrics::spectra, what `simulate` writes). Off, only the force
  /// PSDs behind chatter_band_power_n2 are computed and none is kept: batch and tune records
  /// carry that figure alone, and the other PSDs cost about 5% of a batch job.
  bool spectra = true;
  /// Step metrics: the absolute settling band [m] (the 2% band is relative to the move).
  double settle_band_m = 5e-6;
  /// Ballbar: half-width of the window around each quadrant crossing [degrees of the turn].
  double ballbar_window_deg = 10.0;
};

/// Step-response figures of one channel for a point-to-point trajectory (results/README.md,
/// "Step metrics"). NaN where undefined: the relative figures of a channel that does not move.
struct StepMetrics {
  double move_m = 0.0;             ///< end - start of the channel's reference [m]
  double rise_time_s = 0.0;        ///< 10% to 90% of the move, linearly interpolated [s]
  double overshoot_percent = 0.0;  ///< peak beyond the end, in the move's direction, % of |move|
  /// Time after the reference comes to rest (t_end) until the position stays within 2% of
  /// |move| of the end [s]; 0 if it never leaves the band after t_end. Still outside at the
  /// run's last sample: the time from t_end to the run's end (a lower bound, so a worse run never
  /// reads better) and settled_2pct false.
  double settling_time_2pct_s = 0.0;
  double settling_time_band_s = 0.0;  ///< the same for the absolute band settle_band_m [s]
  bool settled_2pct = true;
  bool settled_band = true;
  double steady_state_error_m = 0.0;   ///< e = reference - position at the last sample [m]
  double max_following_error_m = 0.0;  ///< max |e| over [t_start, t_end] [m]
};

/// A one-sided PSD decimated for the results file (spectrum.h, decimate_log).
struct NamedSpectrum {
  std::string signal;  ///< "tracking_error", "contour_error" or "force"
  int channel = -1;    ///< index into RunMetrics::axes; -1 for the contour error
  std::string unit;    ///< of the density: "m^2/Hz" or "N^2/Hz"
  Spectrum spectrum;
};

/// One reversal spike of the ballbar view at a quadrant crossing of the reference.
struct ReversalSpike {
  double time_s = 0.0;      ///< the crossing [s]
  double angle_deg = 0.0;   ///< polar angle of the crossing about the centre [deg, 0 = +x]
  std::string axis;         ///< the axis that reverses there ("x" or "y")
  double peak_m = 0.0;      ///< signed peak of the radial deviation above the window's median [m]
  double duration_s = 0.0;  ///< time the deviation stays beyond half the peak around it [s]
};

/// The ballbar view of a circle run: radial deviation dr = |p - centre| - R of the true point.
struct BallbarMetrics {
  double circularity_m = 0.0;  ///< max dr - min dr after the ramp-in [m]
  double min_radial_m = 0.0;
  double max_radial_m = 0.0;
  double mean_radial_m = 0.0;
  std::vector<ReversalSpike> spikes;
  /// At most ~1024 points of (polar angle [deg], dr [m]) after the ramp-in, for the polar plot.
  std::vector<double> angle_deg;
  std::vector<double> radial_m;
};

/// Mean |x|, RMS and max |x| of a sampled signal.
struct ErrorStats {
  double mean_abs = 0.0;
  double rms = 0.0;
  double max_abs = 0.0;
};

/// Statistics of one named controller diagnostic signal (sliding variable, adaptive gain).
struct SignalStats {
  std::string name;
  double rms = 0.0;
  double max_abs = 0.0;
  double final_value = 0.0;
};

/// Metrics of one channel (a feed-drive axis, a gantry carriage).
struct AxisMetrics {
  std::string channel;               ///< its name ("x", "y"; "x1", "x2", "y")
  ErrorStats tracking;               ///< e = q_ref - q at sample instants [m]
  double convergence_time_s = 0.0;
  double convergence_band_m = 0.0;
  AxisEnergy energy;
  double control_total_variation_n = 0.0;  ///< sum |tau[k] - tau[k-1]| of the applied force [N]
  double control_hf_energy_n2s = 0.0;      ///< [N^2 s]
  double peak_force_n = 0.0;               ///< max |applied force| [N]
  double saturation_time_s = 0.0;          ///< time the command was clipped [s]
  /// Integral of the applied force's Welch PSD above chatter_cutoff_hz [N^2].
  double chatter_band_power_n2 = 0.0;
  bool has_step = false;  ///< the trajectory is a point-to-point move
  StepMetrics step;
  /// A linear controller (PD, PID; either machine): its analytic loop's figures at the frequency
  /// command's operating point (analysis/frequency_response.h, added by add_loop_figures).
  bool has_loop = false;
  bool closed_loop_stable = false;
  double sensitivity_peak_db = 0.0;  ///< 20 log10 max|S| = -20 log10 (modulus margin); +inf unstable
  double sensitivity_peak_hz = 0.0;
  std::vector<SignalStats> signals;
};

struct ContourMetrics {
  ErrorStats exact;       ///< local nearest-point distance [m], the headline
  ErrorStats tangential;  ///< approximation, extra only
  ErrorStats circular;    ///< approximation, extra only
  double convergence_time_s = 0.0;
};

struct RunMetrics {
  std::int64_t samples = 0;
  double duration_s = 0.0;
  std::vector<AxisMetrics> axes;
  bool has_contour = false;
  ContourMetrics contour;
  PlantEnergy plant_energy;  ///< the machine-wide terms of the energy balance
  /// PSDs of each channel's tracking error, the contour error (when recorded) and each
  /// channel's applied force (decimated to at most kSpectrumBins bins).
  std::vector<NamedSpectrum> spectra;
  bool has_ballbar = false;  ///< a circle on a planar machine
  BallbarMetrics ballbar;
};

/// The most bins a decimated run spectrum keeps.
inline constexpr std::size_t kSpectrumBins = 512;

/// Streams the per-sample quantities of a run into RunMetrics.
class MetricsRecorder {
 public:
  /// Reserves buffers for `max_samples` samples of `axes` channels; contour errors are
  /// recorded when the options ask for them and the plant is `planar`.
  MetricsRecorder(const MetricsOptions& options, const Trajectory& path, int axes,
                  std::int64_t max_samples, double sample_time,
                  std::vector<std::string> signal_names, bool planar);

  /// Tracking error of the channels (reference against true position) and contour error of
  /// the end-effector point `point` against the path at a sample instant. Returns the exact
  /// signed contour error [m] (0 when contour is off). `path_sample` must be the path's
  /// evaluate(t): the contour tracker builds on it.
  double record_position(double t, const PathSample& path_sample, const AxisReference* reference,
                         const double* position, const Eigen::Vector2d& point);
  /// Control quantities of the sample interval starting at this sample.
  void record_control(const double* applied, const double* commanded, const double* signals);
  /// For a point-to-point trajectory: each channel's reference at the move's start and end
  /// (the caller maps the path's points to channels). Without it no step metrics.
  void set_move(const double* channel_start, const double* channel_end);
  /// Closes the run; energies are added by the caller into the returned struct.
  RunMetrics finish(double duration);

 private:
  void record_step(std::size_t axis, double t, double t_prev, double q, double e);
  void record_ballbar(const PathSample& reference, const Eigen::Vector2d& point);
  void finish_spectra(RunMetrics& m) const;
  void finish_step(RunMetrics& m) const;
  void finish_ballbar(RunMetrics& m) const;

  MetricsOptions options_;
  int axes_;
  bool contour_;
  bool planar_;
  double sample_time_;
  std::vector<std::string> signal_names_;
  std::int64_t samples_ = 0;
  std::int64_t control_samples_ = 0;
  std::vector<double> error_;           // signed e [sample * axes + axis]
  std::vector<double> contour_error_;   // signed exact contour error [sample]
  std::vector<double> force_;           // applied force [control sample * axes + axis]
  std::vector<double> radial_;          // ballbar radial deviation [sample]
  std::size_t polar_stride_ = 1;        // every n-th ballbar sample goes to the polar view
  std::vector<double> crossing_angle_;  // polar angle of each crossing [deg]
  std::vector<double> polar_angle_, polar_radial_;
  std::vector<std::int64_t> crossings_;  // samples where the reference crossed a quadrant line
  std::vector<int> crossing_axis_;       // 0: x reverses there, 1: y
  std::optional<CircleGeometry> circle_;
  std::optional<PointToPointMove> move_;
  bool step_ = false;
  std::vector<double> move_start_, move_end_;
  std::vector<double> rise10_, rise90_, overshoot_, last_out_2pct_, last_out_band_, following_;
  std::vector<double> last_q_, last_e_;
  int last_sign_[2] = {};
  std::vector<double> times_;
  std::vector<double> sum_abs_, sum_sq_, max_abs_;
  double contour_sum_abs_[3] = {}, contour_sum_sq_[3] = {}, contour_max_[3] = {};
  std::vector<double> last_applied_, lowpass_, tv_, hf_, peak_, saturated_time_;
  std::vector<double> signal_sum_sq_, signal_max_, signal_last_;
  double chatter_alpha_ = 1.0;
  ContourTracker contour_tracker_;  // the exact contour error, incrementally
};

/// Convergence time of a sampled |e| sequence (see MetricsOptions).
/// |error[k * stride + offset]| is |e| at times[k] (signed or absolute values alike).
double convergence_time(const std::vector<double>& times, const std::vector<double>& abs_error,
                        std::size_t stride, std::size_t offset, double band_factor,
                        double steady_fraction, double* band_out);

}  // namespace feedtune
