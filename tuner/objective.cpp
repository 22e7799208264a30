#include "objective.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace feedtune {

Aggregate aggregate_from_name(const std::string& name) {
  if (name == "mean") return {Aggregate::Kind::kMean, 0.9};
  if (name == "worst") return {Aggregate::Kind::kWorst, 1.0};
  if (name.size() >= 2 && name[0] == 'p') {
    char* end = nullptr;
    const double p = std::strtod(name.c_str() + 1, &end);
    if (end && *end == '\0' && p > 0.0 && p <= 100.0)
      return {Aggregate::Kind::kPercentile, p / 100.0};
  }
  throw std::invalid_argument(
      "expected \"mean\", \"worst\" or a percentile \"p<0-100>\" such as \"p90\"");
}

std::string to_string(const Aggregate& a) {
  switch (a.kind) {
    case Aggregate::Kind::kMean:
      return "mean";
    case Aggregate::Kind::kWorst:
      return "worst";
    default:
      return fmt::format("p{:g}", a.percentile * 100.0);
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
    case Aggregate::Kind::kWorst:
      return *std::max_element(v.begin(), v.end());
    default: {
      std::sort(v.begin(), v.end());
      const double pos = how.percentile * static_cast<double>(v.size() - 1);
      const auto lo = static_cast<std::size_t>(std::floor(pos));
      const std::size_t hi = std::min(lo + 1, v.size() - 1);
      return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
    }
  }
}

double declared_scale(const ObjectiveSpec& objective, double value) {
  if (!objective.log_scale) return value;
  return value > 0.0 ? std::log10(value) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace feedtune
