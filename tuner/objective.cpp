#include "objective.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace feedtune {

const std::vector<std::string>& metric_names() {
  static const std::vector<std::string> names = {
      "rms_contour_error_um", "max_contour_error_um", "mean_contour_error_um", "mean_abs_error_um",
      "rms_error_um",         "max_abs_error_um",     "energy_net_j",          "energy_copper_j",
      "energy_no_regen_j",    "energy_excess_j",      "convergence_time_s",    "saturation_time_s",
      "peak_force_n",         "control_total_variation_n"};
  return names;
}

Metric metric_from_name(const std::string& name) {
  const auto& names = metric_names();
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw std::invalid_argument(fmt::format("expected one of: {}", fmt::join(names, ", ")));
  return static_cast<Metric>(it - names.begin());
}

const std::string& to_string(Metric metric) { return metric_names()[static_cast<std::size_t>(metric)]; }

bool needs_contour(Metric metric) {
  return metric == Metric::kRmsContourErrorUm || metric == Metric::kMaxContourErrorUm ||
         metric == Metric::kMeanContourErrorUm;
}

double metric_value(Metric metric, const RunMetrics& m) {
  constexpr double kUm = 1e6;
  if (needs_contour(metric) && !m.has_contour) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0.0, worst = 0.0, sum_sq_rms = 0.0;
  for (const AxisMetrics& a : m.axes) {
    switch (metric) {
      case Metric::kMeanAbsErrorUm: worst = std::max(worst, a.tracking.mean_abs * kUm); break;
      case Metric::kRmsErrorUm: sum_sq_rms += a.tracking.rms * a.tracking.rms; break;
      case Metric::kMaxAbsErrorUm: worst = std::max(worst, a.tracking.max_abs * kUm); break;
      case Metric::kEnergyNetJ: sum += a.energy.net(); break;
      case Metric::kEnergyCopperJ: sum += a.energy.copper; break;
      case Metric::kEnergyNoRegenJ: sum += a.energy.no_regen(); break;
      case Metric::kEnergyExcessJ: sum += a.energy.excess(); break;
      case Metric::kConvergenceTimeS: worst = std::max(worst, a.convergence_time_s); break;
      case Metric::kSaturationTimeS: worst = std::max(worst, a.saturation_time_s); break;
      case Metric::kPeakForceN: worst = std::max(worst, a.peak_force_n); break;
      case Metric::kControlTotalVariationN: sum += a.control_total_variation_n; break;
      default: break;
    }
  }
  switch (metric) {
    case Metric::kRmsContourErrorUm: return m.contour.exact.rms * kUm;
    case Metric::kMaxContourErrorUm: return m.contour.exact.max_abs * kUm;
    case Metric::kMeanContourErrorUm: return m.contour.exact.mean_abs * kUm;
    // RMS over the axes of the per-axis RMS: the RMS of the error vector's norm / sqrt(axes).
    case Metric::kRmsErrorUm: return m.axes.empty() ? 0.0 : std::sqrt(sum_sq_rms / static_cast<double>(m.axes.size())) * kUm;
    case Metric::kEnergyNetJ:
    case Metric::kEnergyCopperJ:
    case Metric::kEnergyNoRegenJ:
    case Metric::kEnergyExcessJ:
    case Metric::kControlTotalVariationN: return sum;
    default: return worst;
  }
}

Aggregate aggregate_from_name(const std::string& name) {
  if (name == "mean") return {Aggregate::Kind::kMean, 0.9};
  if (name == "worst") return {Aggregate::Kind::kWorst, 1.0};
  if (name.size() >= 2 && name[0] == 'p') {
    char* end = nullptr;
    const double p = std::strtod(name.c_str() + 1, &end);
    if (end && *end == '\0' && p > 0.0 && p <= 100.0) return {Aggregate::Kind::kPercentile, p / 100.0};
  }
  throw std::invalid_argument("expected \"mean\", \"worst\" or a percentile \"p<0-100>\" such as \"p90\"");
}

std::string to_string(const Aggregate& a) {
  switch (a.kind) {
    case Aggregate::Kind::kMean: return "mean";
    case Aggregate::Kind::kWorst: return "worst";
    default: return fmt::format("p{:g}", a.percentile * 100.0);
  }
}

double aggregate(const Aggregate& how, std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  switch (how.kind) {
    case Aggregate::Kind::kMean: {
      double s = 0.0;
      for (const double x : v) s += x;
      return s / static_cast<double>(v.size());
    }
    case Aggregate::Kind::kWorst: return *std::max_element(v.begin(), v.end());
    default: {
      std::sort(v.begin(), v.end());
      const double pos = how.percentile * static_cast<double>(v.size() - 1);
      const auto lo = static_cast<std::size_t>(std::floor(pos));
      const std::size_t hi = std::min(lo + 1, v.size() - 1);
      return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
    }
  }
}

}  // namespace feedtune
