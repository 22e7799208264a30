#include "metrics/metrics.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace feedtune {

namespace {
ErrorStats stats(double sum_abs, double sum_sq, double max_abs, std::int64_t samples) {
  if (samples <= 0) return {};
  const auto n = static_cast<double>(samples);
  return ErrorStats{sum_abs / n, std::sqrt(sum_sq / n), max_abs};
}
}  // namespace

MetricsRecorder::MetricsRecorder(const MetricsOptions& options, const Trajectory& path, int axes,
                                 std::int64_t max_samples, double sample_time,
                                 std::vector<std::string> signal_names, bool planar)
    : options_(options),
      path_(path),
      axes_(axes),
      contour_(options.contour && planar),
      sample_time_(sample_time),
      signal_names_(std::move(signal_names)) {
  const auto n = static_cast<std::size_t>(axes);
  abs_error_.reserve(static_cast<std::size_t>(max_samples) * n);
  times_.reserve(static_cast<std::size_t>(max_samples));
  if (contour_) abs_contour_.reserve(static_cast<std::size_t>(max_samples));
  sum_abs_.assign(n, 0.0);
  sum_sq_.assign(n, 0.0);
  max_abs_.assign(n, 0.0);
  last_applied_.assign(n, 0.0);
  lowpass_.assign(n, 0.0);
  tv_.assign(n, 0.0);
  hf_.assign(n, 0.0);
  peak_.assign(n, 0.0);
  saturated_time_.assign(n, 0.0);
  const std::size_t ns = n * signal_names_.size();
  signal_sum_sq_.assign(ns, 0.0);
  signal_max_.assign(ns, 0.0);
  signal_last_.assign(ns, 0.0);
  chatter_alpha_ = 1.0 - std::exp(-2.0 * std::numbers::pi * options_.chatter_cutoff_hz * sample_time);
}

double MetricsRecorder::record_position(double t, const PathSample& r,
                                        const AxisReference* reference, const double* q,
                                        const Eigen::Vector2d& p) {
  times_.push_back(t);
  for (int i = 0; i < axes_; ++i) {
    const auto a = static_cast<std::size_t>(i);
    const double e = std::abs(reference[i].position - q[i]);
    abs_error_.push_back(e);
    sum_abs_[a] += e;
    sum_sq_[a] += e * e;
    max_abs_[a] = std::max(max_abs_[a], e);
  }
  double signed_contour = 0.0;
  if (contour_) {
    // Start at the current reference point (results/README.md, "Metric definitions"): each sample's search is
    // independent, so a cusp (the heart curve has two, where the path stops and folds back)
    // cannot carry a wrong branch into the following samples.
    const ContourPoint cp = contour_error(path_, p, std::clamp(t, 0.0, path_.duration()),
                                          options_.contour_search);
    signed_contour = cp.signed_distance;
    const double values[3] = {std::abs(cp.signed_distance),
                              std::abs(contour_error_tangential(r, p)),
                              std::abs(contour_error_circular(r, p))};
    for (int k = 0; k < 3; ++k) {
      contour_sum_abs_[k] += values[k];
      contour_sum_sq_[k] += values[k] * values[k];
      contour_max_[k] = std::max(contour_max_[k], values[k]);
    }
    abs_contour_.push_back(values[0]);
  }
  ++samples_;
  return signed_contour;
}

void MetricsRecorder::record_control(const double* applied, const double* commanded,
                                     const double* signals) {
  const std::size_t ns = signal_names_.size();
  for (int i = 0; i < axes_; ++i) {
    const auto a = static_cast<std::size_t>(i);
    const double u = applied[i];
    if (control_samples_ == 0) {
      lowpass_[a] = u;
    } else {
      tv_[a] += std::abs(u - last_applied_[a]);
    }
    last_applied_[a] = u;
    lowpass_[a] += chatter_alpha_ * (u - lowpass_[a]);
    const double hf = u - lowpass_[a];
    hf_[a] += hf * hf * sample_time_;
    peak_[a] = std::max(peak_[a], std::abs(u));
    if (applied[i] != commanded[i]) saturated_time_[a] += sample_time_;
    for (std::size_t k = 0; k < ns; ++k) {
      const double s = signals[a * ns + k];
      signal_sum_sq_[a * ns + k] += s * s;
      signal_max_[a * ns + k] = std::max(signal_max_[a * ns + k], std::abs(s));
      signal_last_[a * ns + k] = s;
    }
  }
  ++control_samples_;
}

double convergence_time(const std::vector<double>& times, const std::vector<double>& abs_error,
                        std::size_t stride, std::size_t offset, double band_factor,
                        double steady_fraction, double* band_out) {
  const std::size_t n = times.size();
  if (n == 0) return 0.0;
  const double t_end = times.back();
  const double t_steady = t_end - steady_fraction * (t_end - times.front());
  double steady_max = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    if (times[k] >= t_steady) steady_max = std::max(steady_max, abs_error[k * stride + offset]);
  }
  const double band = band_factor * steady_max;
  if (band_out) *band_out = band;
  for (std::size_t k = n; k-- > 0;) {
    if (abs_error[k * stride + offset] > band) return k + 1 < n ? times[k + 1] : t_end;
  }
  return times.front();
}

RunMetrics MetricsRecorder::finish(double duration) {
  RunMetrics m;
  m.samples = samples_;
  m.duration_s = duration;
  const auto n_axes = static_cast<std::size_t>(axes_);
  m.axes.resize(n_axes);
  const std::size_t ns = signal_names_.size();
  for (int i = 0; i < axes_; ++i) {
    const auto a = static_cast<std::size_t>(i);
    AxisMetrics& am = m.axes[a];
    am.tracking = stats(sum_abs_[a], sum_sq_[a], max_abs_[a], samples_);
    am.convergence_time_s =
        convergence_time(times_, abs_error_, n_axes, a, options_.convergence_band_factor,
                         options_.steady_state_fraction, &am.convergence_band_m);
    am.control_total_variation_n = tv_[a];
    am.control_hf_energy_n2s = hf_[a];
    am.peak_force_n = peak_[a];
    am.saturation_time_s = saturated_time_[a];
    for (std::size_t k = 0; k < ns; ++k) {
      const auto n = static_cast<double>(std::max<std::int64_t>(control_samples_, 1));
      am.signals.push_back(SignalStats{signal_names_[k], std::sqrt(signal_sum_sq_[a * ns + k] / n),
                                       signal_max_[a * ns + k], signal_last_[a * ns + k]});
    }
  }
  if (contour_) {
    m.has_contour = true;
    m.contour.exact = stats(contour_sum_abs_[0], contour_sum_sq_[0], contour_max_[0], samples_);
    m.contour.tangential = stats(contour_sum_abs_[1], contour_sum_sq_[1], contour_max_[1], samples_);
    m.contour.circular = stats(contour_sum_abs_[2], contour_sum_sq_[2], contour_max_[2], samples_);
    m.contour.convergence_time_s =
        convergence_time(times_, abs_contour_, 1, 0, options_.convergence_band_factor,
                         options_.steady_state_fraction, nullptr);
  }
  return m;
}

}  // namespace feedtune
