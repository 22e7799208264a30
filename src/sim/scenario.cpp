#include "sim/scenario.h"

#include <fmt/format.h>

#include <algorithm>

namespace feedtune {

ScenarioRun run_controller(const Scenario& scenario, const ScenarioController& c) {
  TrialRuns t = run_trials(*scenario.truth, scenario.disturbances, *scenario.trajectory,
                           *c.controller, scenario.options, scenario.trials, c.learning);
  ScenarioRun run;
  run.controller_name = c.name;
  run.logged_trial = t.logged_trial;
  if (t.trials.size() == 1 && scenario.trials.trials == 1) {
    run.summary = std::move(t.trials.front());
    return run;
  }
  TimeSeries log;
  if (t.logged_trial > 0) log = std::move(t.trials[static_cast<std::size_t>(t.logged_trial - 1)].log);
  run.summary = t.trials.back();
  run.summary.log = std::move(log);
  run.summary.wall_time_s = 0.0;
  for (const SimulationSummary& s : t.trials) run.summary.wall_time_s += s.wall_time_s;
  run.trials = std::move(t.trials);
  return run;
}

std::vector<ScenarioRun> run_scenario(const Scenario& scenario) {
  std::vector<ScenarioRun> runs;
  runs.reserve(scenario.controllers.size());
  for (const ScenarioController& c : scenario.controllers) {
    runs.push_back(run_controller(scenario, c));
    if (runs.back().summary.interrupted) break;
  }
  return runs;
}

SizeCheck check_scenario_size(const Scenario& scenario) {
  const SimulationOptions& o = scenario.options;
  const Trajectory& path = *scenario.trajectory;
  const int axes = scenario.truth->channels();
  const int states = static_cast<int>(scenario.truth->state_names().size());
  double metrics = 0.0, logs = 0.0, largest_log_values = 0.0;
  RunFootprint any;
  for (const ScenarioController& c : scenario.controllers) {
    const RunFootprint f = run_footprint(
        o, path, axes, static_cast<int>(c.controller->signal_names().size()), states);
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
  const int trials = scenario.trials.trials;
  e.steps = any.samples * o.substeps * trials;
  e.steps_detail = trials > 1 ? fmt::format("{:.4g} samples x substeps {} x trials {}", any.samples,
                                            o.substeps, trials)
                              : fmt::format("{:.4g} samples x substeps {}", any.samples, o.substeps);
  // Learning keeps, per channel, the reference, the offset, the measured positions and the
  // next offset at every sample.
  const double learning = trials > 1 ? 4.0 * axes * (any.samples + 1.0) * kBytesPerValue : 0.0;
  e.bytes = metrics + learning + logs + text;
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
  return (sample_count(duration, o.sample_time_s) + 1) * scenario.trials.trials *
         static_cast<std::int64_t>(scenario.controllers.size());
}

}  // namespace feedtune
