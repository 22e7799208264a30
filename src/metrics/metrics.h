#pragma once
// Run metrics (definitions: results/README.md): tracking, contour, energy, convergence, chattering.
//
// MetricsRecorder is fed by the simulator at every sample and finished once; it keeps
// preallocated buffers only (no allocation per sample).

#include "metrics/contour_error.h"
#include "plant/plant.h"
#include "trajectory/trajectory.h"

#include <cstdint>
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
  double chatter_cutoff_hz = 200.0;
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
};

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
  /// signed contour error [m] (0 when contour is off).
  double record_position(double t, const PathSample& path_sample, const AxisReference* reference,
                         const double* position, const Eigen::Vector2d& point);
  /// Control quantities of the sample interval starting at this sample.
  void record_control(const double* applied, const double* commanded, const double* signals);
  /// Closes the run; energies are added by the caller into the returned struct.
  RunMetrics finish(double duration);

 private:
  MetricsOptions options_;
  const Trajectory& path_;
  int axes_;
  bool contour_;
  double sample_time_;
  std::vector<std::string> signal_names_;
  std::int64_t samples_ = 0;
  std::int64_t control_samples_ = 0;
  std::vector<double> abs_error_;    // [sample * axes + axis]
  std::vector<double> abs_contour_;  // [sample]
  std::vector<double> times_;
  std::vector<double> sum_abs_, sum_sq_, max_abs_;
  double contour_sum_abs_[3] = {}, contour_sum_sq_[3] = {}, contour_max_[3] = {};
  std::vector<double> last_applied_, lowpass_, tv_, hf_, peak_, saturated_time_;
  std::vector<double> signal_sum_sq_, signal_max_, signal_last_;
  double chatter_alpha_ = 1.0;
};

/// Convergence time of a sampled |e| sequence (see MetricsOptions).
/// abs_error[k * stride + offset] is |e| at times[k].
double convergence_time(const std::vector<double>& times, const std::vector<double>& abs_error,
                        std::size_t stride, std::size_t offset, double band_factor,
                        double steady_fraction, double* band_out);

}  // namespace feedtune
