#include "evaluator.h"

#include "batch/engine.h"
#include "controller/registry.h"
#include "sim/run_size.h"
#include "trajectory/sampled_trajectory.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

namespace feedtune {

struct Evaluator::ReferenceTables {
  std::once_flag built;
  std::vector<TrajectoryPtr> trajectories;  ///< per job of the set
};

Evaluator::Evaluator(const TuningJob& job) : job_(job), tables_(std::make_shared<ReferenceTables>()) {}

const std::vector<TrajectoryPtr>& Evaluator::reference_tables() const {
  std::call_once(tables_->built, [this] {
    // Every evaluation runs the same scenarios: their references are the same at every
    // evaluation, so they are computed once here (about a fifth of a realistic evaluation's
    // time went into the paths' trigonometry). Scenarios sharing a trajectory and a grid
    // share one table.
    std::map<std::string, TrajectoryPtr> shared;
    double bytes = 0.0;
    for (const BatchJob& j : job_.scenario_set.jobs) {
      const Scenario& s = j.scenario;
      const double ts = s.options.sample_time_s;
      const double duration = s.options.duration_s > 0.0 ? s.options.duration_s : s.trajectory->duration();
      const std::int64_t samples = sample_count(duration, ts);
      std::string key;
      try {
        const nlohmann::json doc = nlohmann::json::parse(j.document);
        if (doc.contains("trajectory")) key = doc.at("trajectory").dump();
      } catch (const nlohmann::json::exception&) {
      }
      key = key.empty() ? fmt::format("job {}", j.index) : key + fmt::format("|{:a}|{}", ts, samples);
      TrajectoryPtr& table = shared[key];
      if (!table) {
        const double need = SampledTrajectory::table_bytes(samples);
        if (bytes + need > kReferenceTableBytes) {
          table = s.trajectory;  // too large to keep: evaluated at every sample, as without tables
        } else {
          table = std::make_shared<const SampledTrajectory>(s.trajectory, ts, samples);
          bytes += need;
        }
      }
      tables_->trajectories.push_back(table);
    }
  });
  return tables_->trajectories;
}

std::vector<double> Evaluator::reference_x() const {
  std::vector<double> x(static_cast<std::size_t>(job_.free_gains.size()));
  for (int i = 0; i < job_.free_gains.size(); ++i)
    x[static_cast<std::size_t>(i)] = job_.free_gains.normalized(i);
  return x;
}

std::vector<double> Evaluator::free_values_at(const std::vector<double>& x) const {
  // The reference point maps back to the job's exact values (a log-scale round trip is off
  // in the last bits, and a user compares the reference gains by eye).
  if (x == reference_x()) return job_.free_gains.values();
  GainVector free = job_.free_gains;
  for (int i = 0; i < free.size(); ++i) free.set_normalized(i, x[static_cast<std::size_t>(i)]);
  return free.values();
}

namespace {

// A free gain is the controller's unless the job marks it a learning-law parameter (a job
// built in code without the marks tunes controller gains only).
bool is_learning(const TuningJob& job, std::size_t i) {
  return i < job.free_learning.size() && job.free_learning[i].has_value();
}

}  // namespace

GainVector Evaluator::gains_at(const std::vector<double>& x) const {
  GainVector gains = job_.reference_gains;
  const std::vector<double> values = free_values_at(x);
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!is_learning(job_, i)) gains.set(job_.free_gains.specs()[i].name, values[i]);
  }
  return gains;
}

LearningOptions Evaluator::learning_at(const std::vector<double>& x, LearningOptions base) const {
  const std::vector<double> values = free_values_at(x);
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!is_learning(job_, i)) continue;
    (*job_.free_learning[i] == LearningParameter::kGain ? base.gain : base.q_cutoff_hz) = values[i];
  }
  return base;
}

namespace {

// A scenario's value of a metric: its headline (last trial), or folded over its learning
// trials as the job asks (every trial completed, or the evaluation is infeasible already).
double scenario_value(Metric metric, const JobResult& r, TrialAggregation how) {
  if (r.trials.empty() || how == TrialAggregation::kLast)
    return metric_value(metric, r.summary.metrics);
  double sum = 0.0, worst = -std::numeric_limits<double>::infinity();
  for (const SimulationSummary& t : r.trials) {
    const double v = metric_value(metric, t.metrics);
    sum += v;
    worst = std::max(worst, v);
  }
  return how == TrialAggregation::kMean ? sum / static_cast<double>(r.trials.size()) : worst;
}

}  // namespace

BatchJob Evaluator::job_at(const std::vector<double>& x, int index) const {
  // The plant, disturbances and trajectory objects are shared, immutable; the controller is
  // rebuilt at these gains.
  BatchJob job = job_.scenario_set.jobs.at(static_cast<std::size_t>(index));
  job.scenario.trajectory = reference_tables().at(static_cast<std::size_t>(index));
  job.scenario.trials.learning = learning_at(x, job.scenario.trials.learning);
  job.scenario.controllers.front().controller =
      make_controller(job_.controller_type, gains_at(x), job.scenario.nominal->channel_models(),
                      job.scenario.options.sample_time_s);
  return job;
}

std::optional<Evaluation> Evaluator::evaluate(const std::vector<double>& x, int threads,
                                              const std::atomic<bool>* cancel) const {
  const auto start = std::chrono::steady_clock::now();
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  Evaluation e;
  e.x = x;
  e.gains = free_values_at(x);

  std::vector<BatchJob> jobs;
  std::string build_error;
  for (int i = 0; i < static_cast<int>(job_.scenario_set.jobs.size()); ++i) {
    try {
      jobs.push_back(job_at(x, i));
    } catch (const std::exception& ex) {
      build_error = ex.what();
      break;
    }
  }
  if (!build_error.empty()) {
    e.status = "failed";
    e.reason = fmt::format("the controller rejects these gains: {}", build_error);
    e.objectives.assign(job_.objectives.size(), kNaN);
    e.constraints.assign(job_.constraints.size(), kNaN);
    return e;
  }

  std::vector<JobResult> results(jobs.size());
  BatchOptions options;
  options.threads = threads;
  options.cancel = cancel;
  options.distributable = true;  // a worker rebuilds job i from (i, x): job_at
  options.job_parameters = x;
  options.on_finished = [&](const JobResult& r) { results[static_cast<std::size_t>(r.index)] = r; };
  const BatchSummary summary = run_batch(jobs, {}, options);
  if (summary.cancelled || summary.finished != static_cast<int>(jobs.size())) return std::nullopt;

  // Feasibility: every scenario must complete; the first failure (in set order) is the reason,
  // so the record does not depend on the order in which threads finished.
  double completed = 0.0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const JobResult& r = results[i];
    const double duration = jobs[i].scenario.options.duration_s > 0.0
                                ? jobs[i].scenario.options.duration_s
                                : jobs[i].scenario.trajectory->duration();
    completed += r.failed ? 0.0 : std::min(1.0, r.summary.end_time_s / duration);
    if (!e.status.empty()) continue;
    if (r.failed) {
      e.status = "failed";
    } else if (r.summary.status == RunStatus::kDiverged) {
      e.status = "diverged";
    } else if (r.summary.status == RunStatus::kOutOfBounds) {
      e.status = "out_of_bounds";
    } else {
      continue;
    }
    e.reason =
        fmt::format("scenario {} ({}): {}", i, jobs[i].scenario.description, r.summary.reason);
  }
  e.completed_fraction = completed / static_cast<double>(jobs.size());
  if (!e.status.empty()) {
    e.objectives.assign(job_.objectives.size(), kNaN);
    e.constraints.assign(job_.constraints.size(), kNaN);
  } else {
    const auto trial_value = [&](Metric metric, const JobResult& r) {
      return scenario_value(metric, r, job_.trials);
    };
    auto fold = [&](Metric metric, const Aggregate& how) {
      std::vector<double> values;
      values.reserve(results.size());
      for (const JobResult& r : results) values.push_back(trial_value(metric, r));
      return aggregate(how, std::move(values));
    };
    e.objectives.clear();
    for (const ObjectiveSpec& o : job_.objectives) e.objectives.push_back(fold(o.metric, o.how));
    for (const ConstraintSpec& c : job_.constraints) e.constraints.push_back(fold(c.metric, c.how));
    e.status = "feasible";
    for (std::size_t j = 0; j < job_.constraints.size(); ++j) {
      const ConstraintSpec& c = job_.constraints[j];
      if (!(e.constraints[j] <= c.limit)) {
        e.status = "constraint";
        e.reason = fmt::format("{} {} = {:.6g} > {:.6g}", to_string(c.how), to_string(c.metric),
                               e.constraints[j], c.limit);
        break;
      }
    }
    if (e.status == "feasible" && !std::all_of(e.objectives.begin(), e.objectives.end(),
                                               [](double v) { return std::isfinite(v); })) {
      e.status = "failed";
      e.reason = "an objective is not finite";
    }
    e.feasible = e.status == "feasible";
  }
  e.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return e;
}

}  // namespace feedtune
