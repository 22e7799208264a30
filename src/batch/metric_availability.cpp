#include "batch/metric_availability.h"

#include "analysis/frequency_response.h"

#include <fmt/format.h>

namespace feedtune {

std::string metric_unavailable_reason(Metric metric, const Scenario& scenario) {
  const Plant& plant = *scenario.truth;
  const Trajectory& path = *scenario.trajectory;
  switch (metric) {
    case Metric::kRmsContourErrorUm:
    case Metric::kMaxContourErrorUm:
    case Metric::kMeanContourErrorUm:
      if (!plant.planar())
        return fmt::format("contour metrics need a planar machine; this one has {} channel(s)", plant.channels());
      return {};
    case Metric::kCircularityUm:
      if (!plant.planar() || !path.circle())
        return fmt::format("circularity needs a circle on a planar machine; the trajectory is {} on {} channel(s)",
                           path.name(), plant.channels());
      return {};
    case Metric::kOvershootPercent:
    case Metric::kSettlingTimeS:
    case Metric::kSettlingTimeBandS:
      if (!path.move())
        return fmt::format("step figures need a point-to-point move (trajectory step or s_curve); the trajectory is {}",
                           path.name());
      return {};
    case Metric::kSensitivityPeakDb: {
      // The model's own refusal, asked at one frequency: the one place its conditions live.
      const AnalyticResponse r =
          analytic_response(scenario, *scenario.controllers.front().controller, 0, ExcitationOptions{}.velocity_m_s, {1.0});
      return r.available ? std::string() : r.reason;
    }
    default:
      return {};
  }
}

}  // namespace feedtune
