#include "sim/scenario.h"

#include <fmt/format.h>

#include <algorithm>

namespace feedtune {

std::vector<ScenarioRun> run_scenario(const Scenario& scenario) {
  std::vector<ScenarioRun> runs;
  runs.reserve(scenario.controllers.size());
  for (const ScenarioController& c : scenario.controllers) {
    runs.push_back(ScenarioRun{c.name, simulate(scenario.truth, scenario.disturbances,
                                                 *scenario.trajectory, *c.controller,
                                                 scenario.options)});
    if (runs.back().summary.interrupted) break;
  }
  return runs;
}

SizeCheck check_scenario_size(const Scenario& scenario) {
  const SimulationOptions& o = scenario.options;
  const Trajectory& path = *scenario.trajectory;
  const int axes = scenario.truth.axis_count();
  double metrics = 0.0, logs = 0.0, largest_log_values = 0.0;
  RunFootprint any;
  for (const ScenarioController& c : scenario.controllers) {
    const RunFootprint f =
        run_footprint(o, path, axes, static_cast<int>(c.controller->signal_names().size()));
    metrics = std::max(metrics, f.metrics_bytes);
    logs += f.log_bytes();
    largest_log_values = std::max(largest_log_values, f.log_rows * f.log_columns);
    any = f;
  }
  const double text = largest_log_values * kLogTextBytesPerValue;
  SizeEstimate e;
  e.duration_s = o.duration_s > 0.0 ? o.duration_s : path.duration();
  e.sample_time_s = o.sample_time_s;
  e.samples = any.samples;
  e.steps = any.samples * o.substeps;
  e.steps_detail = fmt::format("{:.4g} samples x substeps {}", any.samples, o.substeps);
  e.bytes = metrics + logs + text;
  e.log_bytes = logs + text;
  e.memory_limit_bytes = o.memory_limit_bytes;
  e.breakdown = fmt::format("metrics {} per sample", human_bytes(metrics / (any.samples + 1.0)));
  if (logs > 0.0) {
    e.breakdown += fmt::format(", logs {} ({} x {:.4g} rows), CSV text {}", human_bytes(logs),
                               scenario.controllers.size(), any.log_rows, human_bytes(text));
  }
  return check_size(e);
}

std::int64_t scenario_samples(const Scenario& scenario) {
  const SimulationOptions& o = scenario.options;
  const double duration = o.duration_s > 0.0 ? o.duration_s : scenario.trajectory->duration();
  return (sample_count(duration, o.sample_time_s) + 1) *
         static_cast<std::int64_t>(scenario.controllers.size());
}

}  // namespace feedtune
