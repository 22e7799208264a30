#pragma once
// Which registry metrics a scenario's runs can give: a tuning job that names one its scenarios
// cannot give is refused when it is read, not failed evaluation by evaluation.

#include "metrics/metric_registry.h"
#include "sim/scenario.h"

#include <string>

namespace feedtune {

/// Why the runs of `scenario` (under its first controller) have no value of `metric`; empty
/// when they have one. The contour metrics need a planar machine; circularity, a circle on a
/// planar machine; the step figures, a point-to-point move (a step or an S-curve); the
/// sensitivity peak, a linear controller on the feed drive with a modelled sensor.
std::string metric_unavailable_reason(Metric metric, const Scenario& scenario);

}  // namespace feedtune
