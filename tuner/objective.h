#pragma once
// What a tuning job measures: named run metrics, aggregated over the scenario set.
//
// A metric is one number per simulated scenario, named and folded over the channels by the
// registry (metrics/metric_registry.h: energies summed over the axes, errors, peak force and
// saturation time the worst axis). An aggregate folds those numbers over the scenario set: the
// mean, the worst (largest) or a percentile.

#include "metrics/metric_registry.h"

#include <cstddef>
#include <string>
#include <vector>

namespace feedtune {

struct Aggregate {
  enum class Kind { kMean, kWorst, kPercentile } kind = Kind::kMean;
  double percentile = 0.9;  ///< in (0, 1], for kPercentile
};

/// "mean", "worst" or "p<NN>" (p90 = 90th percentile). Throws std::invalid_argument.
Aggregate aggregate_from_name(const std::string& name);
std::string to_string(const Aggregate& aggregate);
/// Folds values (linear-interpolation percentile, numpy's default). Empty: NaN.
double aggregate(const Aggregate& how, std::vector<double> values);

/// One objective: a metric folded over the scenario set, minimised. `log_scale` (declared
/// "scale": "log") makes the scalarised subproblems, the hypervolume and the knee see the
/// value's logarithm: for metrics spanning decades (contour error).
struct ObjectiveSpec {
  Metric metric = Metric::kRmsContourErrorUm;
  Aggregate how;
  bool log_scale = false;
};

/// A tuning job has 2 or 3 objectives.
inline constexpr std::size_t kMinObjectives = 2;
inline constexpr std::size_t kMaxObjectives = 3;

/// The value in the objective's declared scale, where the hypervolume and the knee are
/// measured: log10(value) for a log objective (NaN when value <= 0: no logarithm), the value
/// itself for a linear one.
double declared_scale(const ObjectiveSpec& objective, double value);

/// An inequality: the folded metric must not exceed `limit`.
struct ConstraintSpec {
  Metric metric = Metric::kSaturationTimeS;
  Aggregate how{Aggregate::Kind::kWorst, 0.9};
  double limit = 0.0;
};

}  // namespace feedtune
