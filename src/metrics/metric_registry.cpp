#include "metrics/metric_registry.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>

namespace feedtune {

namespace {

constexpr double kUmPerM = 1e6;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<MetricInfo> build_registry() {
  using F = ChannelFold;
  using B = RecordBlock;
  // clang-format off
  std::vector<MetricInfo> r = {
      {Metric::kRmsContourErrorUm, "rms_contour_error_um", "um", F::kContour, kUmPerM,
       nullptr, [](const RunMetrics& m) { return m.contour.exact.rms; },
       nullptr, B::kContour, "rms_contour_error_um", true},
      {Metric::kMaxContourErrorUm, "max_contour_error_um", "um", F::kContour, kUmPerM,
       nullptr, [](const RunMetrics& m) { return m.contour.exact.max_abs; },
       nullptr, B::kContour, "max_abs_contour_error_um", true},
      {Metric::kMeanContourErrorUm, "mean_contour_error_um", "um", F::kContour, kUmPerM,
       nullptr, [](const RunMetrics& m) { return m.contour.exact.mean_abs; },
       nullptr, B::kContour, "mean_abs_contour_error_um", false},
      {Metric::kMeanAbsErrorUm, "mean_abs_error_um", "um", F::kWorst, kUmPerM,
       [](const AxisMetrics& a) { return a.tracking.mean_abs; }, nullptr,
       "mean_abs_error_um", B::kNone, nullptr, true},
      // RMS over the channels of the per-channel RMS: the RMS of the error vector's norm / sqrt(channels).
      {Metric::kRmsErrorUm, "rms_error_um", "um", F::kRms, kUmPerM,
       [](const AxisMetrics& a) { return a.tracking.rms; }, nullptr,
       "rms_error_um", B::kNone, nullptr, false},
      {Metric::kMaxAbsErrorUm, "max_abs_error_um", "um", F::kWorst, kUmPerM,
       [](const AxisMetrics& a) { return a.tracking.max_abs; }, nullptr,
       "max_abs_error_um", B::kNone, nullptr, true},
      {Metric::kEnergyNetJ, "energy_net_j", "J", F::kSum, 1.0,
       [](const AxisMetrics& a) { return a.energy.net(); }, nullptr,
       "energy_net_j", B::kTotal, "energy_net_j", true},
      {Metric::kEnergyCopperJ, "energy_copper_j", "J", F::kSum, 1.0,
       [](const AxisMetrics& a) { return a.energy.copper; }, nullptr,
       "energy_copper_j", B::kTotal, "energy_copper_j", false},
      {Metric::kEnergyNoRegenJ, "energy_no_regen_j", "J", F::kSum, 1.0,
       [](const AxisMetrics& a) { return a.energy.no_regen(); }, nullptr,
       "energy_no_regen_j", B::kTotal, "energy_no_regen_j", false},
      {Metric::kEnergyExcessJ, "energy_excess_j", "J", F::kSum, 1.0,
       [](const AxisMetrics& a) { return a.energy.excess(); }, nullptr,
       "energy_excess_j", B::kTotal, "energy_excess_j", true},
      {Metric::kConvergenceTimeS, "convergence_time_s", "s", F::kWorst, 1.0,
       [](const AxisMetrics& a) { return a.convergence_time_s; }, nullptr,
       "convergence_time_s", B::kNone, nullptr, true},
      {Metric::kSaturationTimeS, "saturation_time_s", "s", F::kWorst, 1.0,
       [](const AxisMetrics& a) { return a.saturation_time_s; }, nullptr,
       "saturation_time_s", B::kNone, nullptr, true},
      {Metric::kPeakForceN, "peak_force_n", "N", F::kWorst, 1.0,
       [](const AxisMetrics& a) { return a.peak_force_n; }, nullptr,
       "peak_force_n", B::kNone, nullptr, false},
      {Metric::kControlTotalVariationN, "control_total_variation_n", "N", F::kSum, 1.0,
       [](const AxisMetrics& a) { return a.control_total_variation_n; }, nullptr,
       "control_total_variation_n", B::kNone, nullptr, false},
      {Metric::kChatterBandPowerN2, "chatter_band_power_n2", "N2", F::kWorst, 1.0,
       [](const AxisMetrics& a) { return a.chatter_band_power_n2; }, nullptr,
       "chatter_band_power_n2", B::kNone, nullptr, false},
      {Metric::kOvershootPercent, "overshoot_percent", "percent", F::kWorst, 1.0,
       [](const AxisMetrics& a) { return a.has_step ? a.step.overshoot_percent : kNaN; }, nullptr,
       "overshoot_percent", B::kNone, nullptr, false},
      {Metric::kSettlingTimeS, "settling_time_s", "s", F::kWorst, 1.0,
       [](const AxisMetrics& a) { return a.has_step ? a.step.settling_time_2pct_s : kNaN; }, nullptr,
       "settling_time_2pct_s", B::kNone, nullptr, false},
      {Metric::kSettlingTimeBandS, "settling_time_band_s", "s", F::kWorst, 1.0,
       [](const AxisMetrics& a) { return a.has_step ? a.step.settling_time_band_s : kNaN; }, nullptr,
       "settling_time_band_s", B::kNone, nullptr, false},
      {Metric::kCircularityUm, "circularity_um", "um", F::kBallbar, kUmPerM,
       nullptr, [](const RunMetrics& m) { return m.ballbar.circularity_m; },
       nullptr, B::kBallbar, "circularity_um", false},
      // The worst channel's peak sensitivity: a bound of 6.02 dB is a modulus margin of 0.5.
      {Metric::kSensitivityPeakDb, "sensitivity_peak_db", "dB", F::kWorst, 1.0,
       [](const AxisMetrics& a) { return a.has_loop ? a.sensitivity_peak_db : kNaN; }, nullptr,
       "sensitivity_peak_db", B::kNone, nullptr, false},
  };
  // clang-format on
  for (std::size_t i = 0; i < r.size(); ++i) {
    // The enum indexes the registry: a reordering is a programming error.
    if (static_cast<std::size_t>(r[i].metric) != i) std::abort();
  }
  return r;
}

}  // namespace

const std::vector<MetricInfo>& metric_registry() {
  static const std::vector<MetricInfo> registry = build_registry();
  return registry;
}

const MetricInfo& metric_info(Metric metric) {
  return metric_registry()[static_cast<std::size_t>(metric)];
}

const std::vector<std::string>& metric_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const MetricInfo& m : metric_registry()) n.emplace_back(m.name);
    return n;
  }();
  return names;
}

Metric metric_from_name(const std::string& name) {
  const auto& names = metric_names();
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end())
    throw std::invalid_argument(fmt::format("expected one of: {}", fmt::join(names, ", ")));
  return static_cast<Metric>(it - names.begin());
}

const std::string& to_string(Metric metric) {
  return metric_names()[static_cast<std::size_t>(metric)];
}

bool needs_contour(Metric metric) {
  const ChannelFold fold = metric_info(metric).fold;
  return fold == ChannelFold::kContour || fold == ChannelFold::kBallbar;
}

double metric_value(Metric metric, const RunMetrics& m) {
  const MetricInfo& info = metric_info(metric);
  switch (info.fold) {
    case ChannelFold::kContour:
      return m.has_contour ? info.run_value(m) * info.scale : kNaN;
    case ChannelFold::kBallbar:
      return m.has_ballbar ? info.run_value(m) * info.scale : kNaN;
    case ChannelFold::kWorst: {
      // As a record's fold (metric_from_json): channels without the number are skipped.
      double worst = 0.0;
      std::size_t counted = 0;
      for (const AxisMetrics& a : m.axes) {
        const double v = info.channel_value(a) * info.scale;
        if (std::isnan(v)) continue;
        worst = counted++ == 0 ? std::max(0.0, v) : std::max(worst, v);
      }
      return counted == 0 && !m.axes.empty() ? kNaN : worst;
    }
    case ChannelFold::kSum: {
      double sum = 0.0;
      for (const AxisMetrics& a : m.axes) sum += info.channel_value(a);
      return sum * info.scale;
    }
    case ChannelFold::kRms: {
      if (m.axes.empty()) return 0.0;
      double sum_sq = 0.0;
      for (const AxisMetrics& a : m.axes) sum_sq += info.channel_value(a) * info.channel_value(a);
      return std::sqrt(sum_sq / static_cast<double>(m.axes.size())) * info.scale;
    }
  }
  std::abort();
}

const std::vector<Metric>& batch_headline_metrics() {
  static const std::vector<Metric> headline = [] {
    std::vector<Metric> h;
    for (const MetricInfo& m : metric_registry()) {
      if (m.batch_headline) h.push_back(m.metric);
    }
    return h;
  }();
  return headline;
}

}  // namespace feedtune
