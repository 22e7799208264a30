#include "metrics/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace feedtune {

namespace {
ErrorStats stats(double sum_abs, double sum_sq, double max_abs, std::int64_t samples) {
  if (samples <= 0) return {};
  const auto n = static_cast<double>(samples);
  return ErrorStats{sum_abs / n, std::sqrt(sum_sq / n), max_abs};
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDegPerRad = 180.0 / std::numbers::pi;
// The relative settling band of the step metrics: 2% of the move.
constexpr double kSettleFraction = 0.02;
// Points of the ballbar's polar plot kept in the results.
constexpr std::size_t kPolarPoints = 1024;

int sign_of(double v) { return v > 0.0 ? 1 : (v < 0.0 ? -1 : 0); }
}  // namespace

MetricsRecorder::MetricsRecorder(const MetricsOptions& options, const Trajectory& path, int axes,
                                 std::int64_t max_samples, double sample_time,
                                 std::vector<std::string> signal_names, bool planar)
    : options_(options),
      axes_(axes),
      contour_(options.contour && planar),
      planar_(planar),
      sample_time_(sample_time),
      signal_names_(std::move(signal_names)),
      contour_tracker_(path, options.contour_search) {
  const auto n = static_cast<std::size_t>(axes);
  const auto samples = static_cast<std::size_t>(max_samples);
  error_.reserve(samples * n);
  force_.reserve(samples * n);
  times_.reserve(samples);
  if (contour_) contour_error_.reserve(samples);
  if (planar_) circle_ = path.circle();
  if (circle_) {
    radial_.reserve(samples);
    crossings_.reserve(64);
    crossing_axis_.reserve(64);
    crossing_angle_.reserve(64);
    // The polar view: at most about kPolarPoints of the samples after the ramp-in.
    const double steady =
        std::max(0.0, static_cast<double>(samples) - circle_->steady_from_s / sample_time);
    polar_stride_ = std::max<std::size_t>(
        1, static_cast<std::size_t>(std::ceil(steady / static_cast<double>(kPolarPoints))));
    polar_angle_.reserve(kPolarPoints + 2);
    polar_radial_.reserve(kPolarPoints + 2);
  }
  move_ = path.move();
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
  chatter_alpha_ =
      1.0 - std::exp(-2.0 * std::numbers::pi * options_.chatter_cutoff_hz * sample_time);
}

double MetricsRecorder::record_position(double t, const PathSample& r,
                                        const AxisReference* reference, const double* q,
                                        const Eigen::Vector2d& p) {
  const double t_prev = times_.empty() ? t : times_.back();
  times_.push_back(t);
  for (int i = 0; i < axes_; ++i) {
    const auto a = static_cast<std::size_t>(i);
    const double signed_e = reference[i].position - q[i];
    const double e = std::abs(signed_e);
    error_.push_back(signed_e);
    if (step_) record_step(a, t, t_prev, q[i], signed_e);
    sum_abs_[a] += e;
    sum_sq_[a] += e * e;
    max_abs_[a] = std::max(max_abs_[a], e);
  }
  double signed_contour = 0.0;
  if (contour_) {
    // The exact local search started at the current reference point (results/README.md,
    // "Metric definitions"), tracked from sample to sample: the tracker answers what that
    // search answers and falls back to it wherever it is in doubt, so a cusp (the heart curve
    // has two, where the path stops and folds back) cannot carry a wrong branch into the
    // following samples.
    const ContourPoint cp = contour_tracker_.next(p, t, r);
    signed_contour = cp.signed_distance;
    const double values[3] = {std::abs(cp.signed_distance),
                              std::abs(contour_error_tangential(r, p)),
                              std::abs(contour_error_circular(r, p))};
    for (int k = 0; k < 3; ++k) {
      contour_sum_abs_[k] += values[k];
      contour_sum_sq_[k] += values[k] * values[k];
      contour_max_[k] = std::max(contour_max_[k], values[k]);
    }
    contour_error_.push_back(cp.signed_distance);
  }
  if (circle_) record_ballbar(r, p);
  ++samples_;
  return signed_contour;
}

void MetricsRecorder::record_control(const double* applied, const double* commanded,
                                     const double* signals) {
  const std::size_t ns = signal_names_.size();
  for (int i = 0; i < axes_; ++i) {
    const auto a = static_cast<std::size_t>(i);
    const double u = applied[i];
    force_.push_back(u);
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

void MetricsRecorder::set_move(const double* channel_start, const double* channel_end) {
  if (!move_) return;
  const auto n = static_cast<std::size_t>(axes_);
  move_start_.assign(channel_start, channel_start + n);
  move_end_.assign(channel_end, channel_end + n);
  rise10_.assign(n, kNaN);
  rise90_.assign(n, kNaN);
  overshoot_.assign(n, 0.0);
  last_out_2pct_.assign(n, -std::numeric_limits<double>::infinity());
  last_out_band_.assign(n, -std::numeric_limits<double>::infinity());
  following_.assign(n, 0.0);
  last_q_.assign(channel_start, channel_start + n);
  last_e_.assign(n, 0.0);
  step_ = true;
}

void MetricsRecorder::record_step(std::size_t a, double t, double t_prev, double q, double e) {
  const double start = move_start_[a];
  const double end = move_end_[a];
  const double d = end - start;
  if (d != 0.0) {
    // Fraction of the move done, and the first (interpolated) time it reaches 10% and 90%.
    const double p = (q - start) / d;
    const double p_prev = (last_q_[a] - start) / d;
    for (const auto& [level, slot] : {std::pair{0.1, &rise10_}, std::pair{0.9, &rise90_}}) {
      double& crossed = (*slot)[a];
      if (!std::isnan(crossed) || p < level) continue;
      crossed = p_prev < level && p > p_prev
                    ? t_prev + (level - p_prev) / (p - p_prev) * (t - t_prev)
                    : t;
    }
    overshoot_[a] = std::max(overshoot_[a], 100.0 * (q - end) / d);
    if (std::abs(q - end) > kSettleFraction * std::abs(d)) last_out_2pct_[a] = t;
  }
  if (std::abs(q - end) > options_.settle_band_m) last_out_band_[a] = t;
  if (t >= move_->t_start && t <= move_->t_end)
    following_[a] = std::max(following_[a], std::abs(e));
  last_q_[a] = q;
  last_e_[a] = e;
}

void MetricsRecorder::record_ballbar(const PathSample& r, const Eigen::Vector2d& p) {
  const Eigen::Vector2d d = p - circle_->centre;
  const double radial = d.norm() - circle_->radius_m;
  radial_.push_back(radial);
  const double t = times_.back();
  if (t >= circle_->steady_from_s - 0.5 * sample_time_ &&
      static_cast<std::size_t>(samples_) % polar_stride_ == 0) {
    polar_angle_.push_back(std::atan2(d.y(), d.x()) * kDegPerRad);
    polar_radial_.push_back(radial);
  }
  // A quadrant line of the reference crossed: x - cx changing sign is the top or bottom,
  // where y reverses; y - cy changing sign is a side, where x reverses.
  const Eigen::Vector2d rel = r.position - circle_->centre;
  for (int c = 0; c < 2; ++c) {
    const int s = sign_of(rel[c]);
    if (s == 0) continue;
    if (last_sign_[c] != 0 && s != last_sign_[c]) {
      crossings_.push_back(samples_);
      crossing_axis_.push_back(c == 0 ? 1 : 0);
      // On the vertical line (c = 0) the point is at the top (90) or bottom (-90); on the
      // horizontal one at the right (0) or left (180).
      const int other = sign_of(rel[1 - c]);
      crossing_angle_.push_back(c == 0 ? 90.0 * other : (other > 0 ? 0.0 : 180.0));
    }
    last_sign_[c] = s;
  }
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
    if (times[k] >= t_steady)
      steady_max = std::max(steady_max, std::abs(abs_error[k * stride + offset]));
  }
  const double band = band_factor * steady_max;
  if (band_out) *band_out = band;
  for (std::size_t k = n; k-- > 0;) {
    if (std::abs(abs_error[k * stride + offset]) > band) return k + 1 < n ? times[k + 1] : t_end;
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
        convergence_time(times_, error_, n_axes, a, options_.convergence_band_factor,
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
    m.contour.tangential =
        stats(contour_sum_abs_[1], contour_sum_sq_[1], contour_max_[1], samples_);
    m.contour.circular = stats(contour_sum_abs_[2], contour_sum_sq_[2], contour_max_[2], samples_);
    m.contour.convergence_time_s =
        convergence_time(times_, contour_error_, 1, 0, options_.convergence_band_factor,
                         options_.steady_state_fraction, nullptr);
  }
  finish_spectra(m);
  if (step_) finish_step(m);
  if (circle_) finish_ballbar(m);
  return m;
}

void MetricsRecorder::finish_spectra(RunMetrics& m) const {
  const double fs = 1.0 / sample_time_;
  const auto n_axes = static_cast<std::size_t>(axes_);
  const auto spectrum_of = [&](const std::vector<double>& buffer, std::size_t stride,
                               std::size_t offset) {
    const std::size_t count = buffer.size() / stride;
    return welch_psd(buffer.data() + offset, count, stride, fs, default_segment_length(count));
  };
  for (std::size_t a = 0; a < n_axes && options_.spectra; ++a) {
    m.spectra.push_back(NamedSpectrum{"tracking_error", static_cast<int>(a), "m^2/Hz",
                                      decimate_log(spectrum_of(error_, n_axes, a), kSpectrumBins)});
  }
  if (contour_ && options_.spectra) {
    m.spectra.push_back(
        NamedSpectrum{"contour_error", -1, "m^2/Hz",
                      decimate_log(spectrum_of(contour_error_, 1, 0), kSpectrumBins)});
  }
  for (std::size_t a = 0; a < n_axes; ++a) {
    const Spectrum force = spectrum_of(force_, n_axes, a);
    m.axes[a].chatter_band_power_n2 = band_power_above(force, options_.chatter_cutoff_hz);
    if (options_.spectra)
      m.spectra.push_back(NamedSpectrum{"force", static_cast<int>(a), "N^2/Hz",
                                        decimate_log(force, kSpectrumBins)});
  }
}

void MetricsRecorder::finish_step(RunMetrics& m) const {
  const double t_last = times_.empty() ? 0.0 : times_.back();
  // Outside the band at the last sample: not settled, and the time observed is a lower bound.
  const auto settling = [&](double last_out, bool* settled) {
    *settled = !(last_out >= t_last && samples_ > 0);
    return std::max(0.0, (*settled ? last_out + sample_time_ : t_last) - move_->t_end);
  };
  for (std::size_t a = 0; a < m.axes.size(); ++a) {
    StepMetrics& s = m.axes[a].step;
    m.axes[a].has_step = true;
    s.move_m = move_end_[a] - move_start_[a];
    const bool moves = s.move_m != 0.0;
    s.rise_time_s = moves ? rise90_[a] - rise10_[a] : kNaN;
    s.overshoot_percent = moves ? overshoot_[a] : kNaN;
    s.settling_time_2pct_s = moves ? settling(last_out_2pct_[a], &s.settled_2pct) : kNaN;
    s.settling_time_band_s = settling(last_out_band_[a], &s.settled_band);
    s.steady_state_error_m = last_e_[a];
    s.max_following_error_m = following_[a];
  }
}

void MetricsRecorder::finish_ballbar(RunMetrics& m) const {
  const std::size_t n = radial_.size();
  std::size_t first = 0;
  while (first < n && times_[first] < circle_->steady_from_s - 0.5 * sample_time_) ++first;
  if (first >= n) return;
  BallbarMetrics& b = m.ballbar;
  m.has_ballbar = true;
  const auto begin = radial_.begin() + static_cast<std::ptrdiff_t>(first);
  const auto [lo, hi] = std::minmax_element(begin, radial_.end());
  b.min_radial_m = *lo;
  b.max_radial_m = *hi;
  b.circularity_m = *hi - *lo;
  double sum = 0.0;
  for (std::size_t k = first; k < n; ++k) sum += radial_[k];
  b.mean_radial_m = sum / static_cast<double>(n - first);
  b.angle_deg = polar_angle_;
  b.radial_m = polar_radial_;
  // Reversal spikes: the window's median is the local baseline (a spike is narrow against it).
  const auto half = static_cast<std::size_t>(
      std::llround(options_.ballbar_window_deg / 360.0 * circle_->turn_period_s / sample_time_));
  if (half == 0) return;
  std::vector<double> window;
  for (std::size_t c = 0; c < crossings_.size(); ++c) {
    const auto k = static_cast<std::size_t>(crossings_[c]);
    if (k < first + half || k + half >= n) continue;
    window.assign(radial_.begin() + static_cast<std::ptrdiff_t>(k - half),
                  radial_.begin() + static_cast<std::ptrdiff_t>(k + half + 1));
    auto mid = window.begin() + static_cast<std::ptrdiff_t>(half);
    std::nth_element(window.begin(), mid, window.end());
    const double baseline = *mid;
    std::size_t peak = k - half;
    for (std::size_t j = k - half; j <= k + half; ++j) {
      if (std::abs(radial_[j] - baseline) > std::abs(radial_[peak] - baseline)) peak = j;
    }
    const double height = radial_[peak] - baseline;
    const auto beyond_half = [&](std::size_t j) {
      return height != 0.0 && (radial_[j] - baseline) / height >= 0.5;
    };
    std::size_t left = peak, right = peak;
    while (left > k - half && beyond_half(left - 1)) --left;
    while (right < k + half && beyond_half(right + 1)) ++right;
    ReversalSpike s;
    s.time_s = times_[k];
    s.angle_deg = crossing_angle_[c];
    s.axis = std::string(1, crossing_axis_[c] == 0 ? 'x' : 'y');
    s.peak_m = height;
    s.duration_s = height == 0.0 ? 0.0 : static_cast<double>(right - left + 1) * sample_time_;
    b.spikes.push_back(s);
  }
}

}  // namespace feedtune
