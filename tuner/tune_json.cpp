#include "tune_json.h"

#include "population_search.h"

#include "batch/metric_availability.h"
#include "controller/registry.h"
#include "io/json_reader.h"
#include "io/results_json.h"
#include "io/scenario_json.h"
#include "io/study_json.h"
#include "io/text_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>

namespace feedtune {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

GainScale read_scale(JsonReader& r, GainScale fallback) {
  const std::string s =
      r.string("scale", fallback == GainScale::kLog ? "log" : "linear", {"linear", "log"});
  return s == "log" ? GainScale::kLog : GainScale::kLinear;
}

template <typename Spec>
void read_metric(JsonReader& r, Spec& spec, const std::string& default_aggregate) {
  const std::string metric = r.required_string("metric", metric_names());
  spec.metric = metric_from_name(metric);
  const std::string how = r.string("aggregate", default_aggregate);
  try {
    spec.how = aggregate_from_name(how);
  } catch (const std::invalid_argument& e) {
    r.fail("aggregate", e.what());
  }
}

nlohmann::ordered_json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

double number_from(const nlohmann::ordered_json& j) {
  if (j.is_null()) return kNaN;
  if (!j.is_number()) throw std::invalid_argument("expected a number or null");
  return j.get<double>();
}

nlohmann::ordered_json all_gains_json(const GainVector& g) {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  for (int i = 0; i < g.size(); ++i) out[g.specs()[static_cast<std::size_t>(i)].name] = g.value(i);
  return out;
}

// Bounds of the learning gain: with a closed loop of unit gain in its band, the standard law's
// error contracts from trial to trial, e_{k+1} ~ (1 - gamma) e_k, only for 0 < gamma < 2.
constexpr double kLearningGainMax = 2.0;
// Bounds of the Q filter's cutoff: below 0.1 Hz its transient spans any trial; the top is 90%
// of the set's lowest Nyquist frequency (the scenario refuses a cutoff at or above it).
constexpr double kQCutoffMinHz = 0.1;
constexpr double kQCutoffMaxNyquistFraction = 0.9;

// The free-gain declaration of a learning-law parameter over the scenario set: its admissible
// range, default scale and the reference value, the one the set's scenarios share. Throws
// InputError at `pointer` when the set cannot tune it.
GainSpec learning_parameter_spec(LearningParameter parameter, const Study& set,
                                 const std::string& file, const std::string& pointer) {
  const bool gain = parameter == LearningParameter::kGain;
  const std::string name = gain ? kLearningGainName : kLearningQCutoffName;
  double largest_sample_time = 0.0;
  std::optional<double> reference;
  for (const BatchJob& j : set.jobs) {
    const TrialPlan& plan = j.scenario.trials;
    const std::string which =
        fmt::format("scenario {} of the set ({})", j.index, j.scenario.description.substr(0, 120));
    if (plan.trials < 2) {
      throw InputError(file, pointer, name,
                       fmt::format("tunes the learning law between trials, but {} runs 1 trial: "
                                   "give the set's scenarios \"trials\": N > 1",
                                   which));
    }
    if (!gain && plan.learning.law == LearningOptions::Law::kAsPublished) {
      throw InputError(
          file, pointer, name,
          fmt::format("{} learns with the as_published law, which has no Q filter", which));
    }
    const double value = gain ? plan.learning.gain : plan.learning.q_cutoff_hz;
    if (reference && *reference != value) {
      throw InputError(file, pointer, name,
                       fmt::format("the set's scenarios learn with different values ({} and {} "
                                   "in {}): its reference value must be one",
                                   *reference, value, which));
    }
    reference = value;
    largest_sample_time = std::max(largest_sample_time, j.scenario.options.sample_time_s);
  }
  GainSpec spec;
  spec.name = name;
  if (gain) {
    spec.lower = 0.0;
    spec.upper = kLearningGainMax;
    spec.scale = GainScale::kLinear;
    spec.doc = "learning gain gamma of the set's learning law";
  } else {
    spec.lower = kQCutoffMinHz;
    spec.upper = kQCutoffMaxNyquistFraction * 0.5 / largest_sample_time;
    spec.scale = GainScale::kLog;
    spec.unit = "Hz";
    spec.doc = "cutoff of the learning law's zero-phase Q filter";
  }
  spec.default_value = reference.value_or(spec.lower);
  return spec;
}

}  // namespace

const std::vector<std::string>& job_algorithm_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> all = search_algorithm_names();
    all.emplace_back(kHybridAlgorithmName);
    return all;
  }();
  return names;
}

void set_job_algorithm(TuningSearch& search, const std::string& name, bool keep_share) {
  search.algorithm_is_default = false;
  if (name != kHybridAlgorithmName) {
    search.algorithm = search_algorithm_from_name(name);
    return;
  }
  search.algorithm = SearchAlgorithm::kNspso;
  if (!keep_share) search.population_share = kHybridPopulationShare;
}

void choose_default_algorithm(TuningSearch& search, int evaluations) {
  if (!search.algorithm_is_default) return;
  const bool fits = population_rule_violation(SearchAlgorithm::kNspso, search.population,
                                              population_budget(search, evaluations))
                        .empty();
  search.algorithm = fits ? SearchAlgorithm::kNspso : SearchAlgorithm::kBobyqa;
}

TuningJob load_tuning_job(const std::string& path) {
  return as_input_error(path, [&]() -> TuningJob {
    const std::string text = read_text_file(path, "the tuning job");
    const nlohmann::json root = parse_json_text(text, path);
    const std::string base_dir = [&] {
      const std::string d = std::filesystem::path(path).parent_path().string();
      return d.empty() ? std::string(".") : d;
    }();
    JsonReader r(root, "", path);
    TuningJob job;
    job.source_file = path;
    job.fingerprint = fingerprint(text);
    job.name = r.file_name("name", std::filesystem::path(path).stem().string());
    job.description = r.string("description", "");

    // Controller and its reference gains.
    JsonReader controller = r.object("controller");
    job.controller_type = controller.required_string("type", controller_types());
    const nlohmann::json* fixed = nullptr;
    if (controller.has("gains")) {
      controller.object("gains");
      fixed = &controller.value().at("gains");
    }
    job.reference_gains = GainVector(controller_gain_specs(job.controller_type));
    apply_gains(job.reference_gains, fixed, controller.pointer("gains"), path);
    controller.finish();

    // Objectives (two or three), constraints.
    const std::vector<std::pair<const char*, bool>> default_objectives = {
        {"rms_contour_error_um", true}, {"energy_net_j", false}};
    const bool objectives_given = r.has("objectives");
    if (objectives_given) {
      const nlohmann::json& list = r.array("objectives");
      if (list.size() < kMinObjectives || list.size() > kMaxObjectives)
        r.fail("objectives", fmt::format("expected 2 or 3 objectives (the front is two- or "
                                         "three-dimensional), got {}",
                                         list.size()));
      job.objectives.assign(list.size(), ObjectiveSpec{});
      for (std::size_t k = 0; k < list.size(); ++k) {
        JsonReader o(list[k], fmt::format("/objectives/{}", k), path);
        read_metric(o, job.objectives[k], "mean");
        job.objectives[k].log_scale = o.string("scale", "linear", {"linear", "log"}) == "log";
        o.finish();
      }
      // The same objective twice has no trade-off to show: its front is one point.
      for (std::size_t k = 1; k < job.objectives.size(); ++k) {
        for (std::size_t j = 0; j < k; ++j) {
          if (job.objectives[j].metric == job.objectives[k].metric &&
              to_string(job.objectives[j].how) == to_string(job.objectives[k].how)) {
            throw InputError(path, fmt::format("/objectives/{}", k),
                             to_string(job.objectives[k].metric),
                             fmt::format("the same objective twice (metric and aggregation, as "
                                         "/objectives/{}): the objectives must differ",
                                         j));
          }
        }
      }
    } else {
      for (std::size_t k = 0; k < 2; ++k) {
        job.objectives[k].metric = metric_from_name(default_objectives[k].first);
        job.objectives[k].log_scale = default_objectives[k].second;
      }
    }
    if (r.has("constraints")) {
      const nlohmann::json& list = r.array("constraints");
      for (std::size_t k = 0; k < list.size(); ++k) {
        JsonReader o(list[k], fmt::format("/constraints/{}", k), path);
        ConstraintSpec spec;
        read_metric(o, spec, "worst");
        spec.limit = o.required_number("max", NumberRule::kNonNegative);
        o.finish();
        job.constraints.push_back(spec);
      }
    }

    if (r.has("budget")) {
      JsonReader b = r.object("budget");
      job.budget.evaluations =
          static_cast<int>(b.integer("evaluations", job.budget.evaluations, 1));
      job.budget.wall_time_s = b.number("wall_time_s", 0.0, NumberRule::kNonNegative);
      b.finish();
    }
    if (r.has("search")) {
      JsonReader s = r.object("search");
      const std::string algorithm =
          s.string("algorithm", kHybridAlgorithmName, job_algorithm_names());
      std::vector<std::string> local_names;
      for (const char* n : {"bobyqa", "sbplx", "cobyla"}) local_names.emplace_back(n);
      job.search.local_algorithm =
          search_algorithm_from_name(s.string("local_algorithm", "bobyqa", local_names));
      const std::string kind = s.string("scalarization", "achievement", scalarization_names());
      job.search.scalarization = static_cast<Scalarization>(
          std::find(scalarization_names().begin(), scalarization_names().end(), kind) -
          scalarization_names().begin());
      job.search.front_points =
          static_cast<int>(s.integer("front_points", job.search.front_points, 2));
      job.search.population = static_cast<int>(s.integer("population", 0, 0));
      job.search.reuse_budget = s.boolean("reuse_budget", true);
      const bool hybrid = algorithm == kHybridAlgorithmName;
      job.search.population_share = s.number(
          "population_share", hybrid ? kHybridPopulationShare : 1.0, NumberRule::kPositive);
      if (job.search.population_share > 1.0)
        s.fail("population_share", "expected a share of the budget in (0, 1]");
      set_job_algorithm(job.search, algorithm, /*keep_share=*/true);
      job.search.algorithm_is_default = !s.has("algorithm");
      choose_default_algorithm(job.search, job.budget.evaluations);
      if (job.objectives.size() > 2 &&
          job.search.scalarization == Scalarization::kEpsilonConstraint)
        s.fail("scalarization",
               "epsilon_constraint bounds one objective against one other: with 3 objectives "
               "use achievement or weighted_sum");
      if (job.objectives.size() > 2 && job.search.front_points < 3)
        s.fail("front_points", "expected at least 3 with 3 objectives (one anchor each)");
      // A population algorithm's size rule (any budget), then the budget it needs.
      if (const std::string why = population_rule_violation(
              job.search.algorithm, job.search.population, std::numeric_limits<int>::max());
          !why.empty())
        s.fail("population", why);
      if (const std::string why =
              population_rule_violation(job.search.algorithm, job.search.population,
                                        population_budget(job.search, job.budget.evaluations));
          !why.empty())
        r.fail("budget", why);
      s.finish();
    } else {
      set_job_algorithm(job.search, kHybridAlgorithmName, /*keep_share=*/false);
      job.search.algorithm_is_default = true;
      choose_default_algorithm(job.search, job.budget.evaluations);
    }
    if (job.search.algorithm != SearchAlgorithm::kRandom &&
        job.budget.evaluations < job.search.front_points) {
      r.fail("budget", fmt::format("expected at least one evaluation per front point ({})",
                                   job.search.front_points));
    }
    if (r.has("hypervolume")) {
      JsonReader h = r.object("hypervolume");
      if (h.has("reference_point")) {
        const std::vector<double> p = h.numbers("reference_point");
        if (p.size() != job.objectives.size())
          h.fail("reference_point",
                 fmt::format("expected {} numbers, one per objective", job.objectives.size()));
        for (std::size_t k = 0; k < p.size(); ++k) {
          // The hypervolume is measured in the declared scale: a log objective's reference
          // needs a logarithm; a linear one may have any sign (energy excess below zero).
          if (job.objectives[k].log_scale && !(p[k] > 0.0)) {
            throw InputError(path, fmt::format("{}/{}", h.pointer("reference_point"), k),
                             fmt::format("{}", p[k]),
                             fmt::format("objective {} ({}) has \"scale\": \"log\": its "
                                         "reference must be > 0 (the hypervolume takes its "
                                         "log10)",
                                         k, to_string(job.objectives[k].metric)));
          }
        }
        job.reference_point = p;
      }
      job.reference_point_factor =
          h.number("reference_factor", job.reference_point_factor, NumberRule::kPositive);
      if (job.reference_point_factor <= 1.0)
        h.fail("reference_factor",
               "expected a factor > 1 (the reference gains must lie inside the box)");
      h.finish();
    }
    job.seed =
        static_cast<std::uint64_t>(r.integer("seed", 1, 0, std::numeric_limits<long long>::max()));
    const std::string trials = r.string("trials", "last", {"last", "mean", "worst"});
    job.trials = trials == "mean"    ? TrialAggregation::kMean
                 : trials == "worst" ? TrialAggregation::kWorst
                                     : TrialAggregation::kLast;

    // Scenario set: a study file or an inline study object, without controllers (the tuner
    // supplies the tuned one).
    nlohmann::json set;
    StudySource source;
    if (!r.has("scenario_set"))
      r.fail("scenario_set", "expected a study file name or an inline study object");
    const nlohmann::json& node = root.at("scenario_set");
    if (node.is_string()) {
      r.string("scenario_set", "");
      const std::filesystem::path file = std::filesystem::path(base_dir) / node.get<std::string>();
      set = read_json_file(file.string());
      source.file = file.string();
      source.base_dir = file.parent_path().empty() ? "." : file.parent_path().string();
      source.default_name = file.stem().string();
    } else {
      r.object("scenario_set");
      set = node;
      source.file = path;
      source.pointer = "/scenario_set";
      source.base_dir = base_dir;
      source.default_name = job.name + "_set";
    }
    if (!set.is_object())
      throw InputError(source.file, source.pointer, describe(set), "expected a study object");
    if (set.contains("controllers")) {
      throw InputError(source.file, source.pointer + "/controllers", "",
                       "a tuning scenario set names no controllers: the job's \"controller\" is "
                       "tuned on every scenario");
    }
    set["controllers"] =
        nlohmann::json::array({{{"name", "tuned"},
                                {"type", job.controller_type},
                                {"gains", nlohmann::json(all_gains_json(job.reference_gains))}}});
    source.fingerprint = job.fingerprint;
    job.scenario_set = parse_study(set, source);

    // Free gains: names, or objects narrowing bounds / changing the scale; a name may also be
    // a learning-law parameter of the set (after the set, whose learning it reads).
    const nlohmann::json& free = r.array("free_gains");
    if (free.empty()) r.fail("free_gains", "expected at least one gain to tune");
    std::vector<std::string> names;
    for (const GainSpec& s : job.reference_gains.specs()) names.push_back(s.name);
    std::vector<std::string> accepted = names;
    accepted.emplace_back(kLearningGainName);
    accepted.emplace_back(kLearningQCutoffName);
    std::vector<GainSpec> specs;
    for (std::size_t i = 0; i < free.size(); ++i) {
      const std::string p = fmt::format("/free_gains/{}", i);
      const nlohmann::json* entry = &free[i];
      if (!entry->is_string() && !entry->is_object()) {
        throw InputError(path, p, describe(*entry),
                         "expected a gain name or {\"name\", \"lower\", \"upper\", \"scale\"}");
      }
      std::optional<JsonReader> g;
      std::string name;
      if (entry->is_string()) {
        name = entry->get<std::string>();
      } else {
        g.emplace(*entry, p, path);
        name = g->required_string("name", accepted);
      }
      const int index = job.reference_gains.index(name);
      std::optional<LearningParameter> learning;
      if (index < 0 && name == kLearningGainName) learning = LearningParameter::kGain;
      if (index < 0 && name == kLearningQCutoffName) learning = LearningParameter::kQCutoffHz;
      if (index < 0 && !learning) {
        throw InputError(path, p, describe(*entry),
                         fmt::format("expected a gain of {}: {} (or a learning parameter of the "
                                     "set's trials: {}, {})",
                                     job.controller_type, fmt::join(names, ", "), kLearningGainName,
                                     kLearningQCutoffName));
      }
      // `own`: the admissible range and default scale; `reference`: the reference value.
      const GainSpec own = learning ? learning_parameter_spec(*learning, job.scenario_set, path, p)
                                    : job.reference_gains.specs()[static_cast<std::size_t>(index)];
      const double reference = learning ? own.default_value : job.reference_gains.value(index);
      GainSpec spec = own;
      if (g) {
        spec.lower = g->number("lower", spec.lower);
        spec.upper = g->number("upper", spec.upper);
        spec.scale = read_scale(*g, spec.scale);
        if (spec.lower < own.lower || spec.upper > own.upper || spec.lower >= spec.upper) {
          g->fail("lower",
                  fmt::format("expected {} <= lower < upper <= {} (the {}'s admissible range)",
                              own.lower, own.upper, learning ? "learning parameter" : "gain"));
        }
        if (spec.scale == GainScale::kLog && spec.lower <= 0.0)
          g->fail("scale", "a log scale needs lower > 0");
        g->finish();
      }
      for (const GainSpec& other : specs) {
        if (other.name == spec.name)
          throw InputError(path, p, describe(*entry), "each gain may be listed once");
      }
      // The search starts at the reference value, clamped into the searched range.
      spec.default_value = std::clamp(reference, spec.lower, spec.upper);
      specs.push_back(spec);
      job.free_learning.push_back(learning);
    }
    job.free_gains = GainVector(specs);
    r.finish();

    // A metric some scenario of the set cannot give would fail every evaluation: refuse it here.
    const auto check_available = [&](Metric metric, const std::string& pointer) {
      for (const BatchJob& j : job.scenario_set.jobs) {
        const std::string reason = metric_unavailable_reason(metric, j.scenario);
        if (!reason.empty())
          throw InputError(path, pointer, to_string(metric),
                           fmt::format("scenario {} of the set ({}) cannot give it: {}", j.index,
                                       j.scenario.description, reason));
      }
    };
    for (std::size_t k = 0; k < job.objectives.size(); ++k)
      check_available(job.objectives[k].metric,
                      objectives_given ? fmt::format("/objectives/{}/metric", k) : "/objectives");
    for (std::size_t k = 0; k < job.constraints.size(); ++k)
      check_available(job.constraints[k].metric, fmt::format("/constraints/{}/metric", k));
    // A run past a worst-case bound is infeasible whatever follows: stop it there.
    for (const ConstraintSpec& c : job.constraints) {
      if (c.how.kind != Aggregate::Kind::kWorst) continue;
      for (BatchJob& j : job.scenario_set.jobs) {
        AbortBounds& a = j.scenario.options.abort;
        if (c.metric == Metric::kMaxContourErrorUm)
          a.max_contour_error_m = std::min(a.max_contour_error_m, c.limit * 1e-6);
        if (c.metric == Metric::kSaturationTimeS)
          a.max_saturation_time_s = std::min(a.max_saturation_time_s, c.limit);
        if (c.metric == Metric::kMaxAbsErrorUm)
          a.max_tracking_error_m = std::min(a.max_tracking_error_m, c.limit * 1e-6);
      }
    }
    return job;
  });
}

namespace {

nlohmann::ordered_json objectives_json(const ObjectiveVector& f) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const double v : f) out.push_back(number_or_null(v));
  return out;
}

}  // namespace

nlohmann::ordered_json evaluation_to_json(const TuningJob& job, const Evaluation& e) {
  nlohmann::ordered_json gains = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < e.gains.size(); ++i)
    gains[job.free_gains.specs()[i].name] = e.gains[i];
  nlohmann::ordered_json constraints = nlohmann::ordered_json::array();
  for (const double v : e.constraints) constraints.push_back(number_or_null(v));
  return {{"run", e.run},
          {"index", e.index},
          {"x", e.x},
          {"gains", gains},
          {"status", e.status},
          {"reason", e.reason},
          {"objectives", objectives_json(e.objectives)},
          {"constraints", constraints},
          {"completed_fraction", e.completed_fraction},
          {"wall_time_s", e.wall_time_s}};
}

Evaluation evaluation_from_json(const nlohmann::ordered_json& j) {
  try {
    Evaluation e;
    e.run = j.at("run").get<int>();
    e.index = j.at("index").get<int>();
    e.x = j.at("x").get<std::vector<double>>();
    for (auto it = j.at("gains").begin(); it != j.at("gains").end(); ++it)
      e.gains.push_back(it->get<double>());
    e.status = j.at("status").get<std::string>();
    e.reason = j.at("reason").get<std::string>();
    e.feasible = e.status == "feasible";
    const auto& o = j.at("objectives");
    if (!o.is_array() || o.size() < kMinObjectives || o.size() > kMaxObjectives)
      throw std::invalid_argument("expected 2 or 3 objectives");
    for (const auto& v : o) e.objectives.push_back(number_from(v));
    for (const auto& c : j.at("constraints")) e.constraints.push_back(number_from(c));
    e.completed_fraction = j.at("completed_fraction").get<double>();
    e.wall_time_s = j.at("wall_time_s").get<double>();
    return e;
  } catch (const nlohmann::json::exception& ex) {
    throw std::invalid_argument(fmt::format("malformed evaluation record: {}", ex.what()));
  }
}

namespace {

// The free learning-law parameters at `x` as keys of a scenario's "learning" block (empty
// when the job tunes none).
nlohmann::ordered_json free_learning_json(const TuningJob& job, const std::vector<double>& x) {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  const LearningOptions l =
      Evaluator(job).learning_at(x, job.scenario_set.jobs.front().scenario.trials.learning);
  for (const std::optional<LearningParameter>& p : job.free_learning) {
    if (p == LearningParameter::kGain) out["gain"] = l.gain;
    if (p == LearningParameter::kQCutoffHz) out["q_cutoff_hz"] = l.q_cutoff_hz;
  }
  return out;
}

nlohmann::ordered_json point_json(const TuningJob& job, const TuningResult& r, int index) {
  if (index < 0) return nullptr;
  const Evaluation& e = r.archive[static_cast<std::size_t>(index)];
  const Evaluator evaluator(job);
  nlohmann::ordered_json point = {{"evaluation", index},
                                  {"objectives", objectives_json(e.objectives)},
                                  {"status", e.status},
                                  {"gains", all_gains_json(evaluator.gains_at(e.x))}};
  if (nlohmann::ordered_json l = free_learning_json(job, e.x); !l.empty()) point["learning"] = l;
  return point;
}

}  // namespace

nlohmann::ordered_json tuning_results_json(const TuningJob& job, const TuningResult& r,
                                           const nlohmann::ordered_json& context,
                                           const std::string& points_file) {
  nlohmann::ordered_json free = nlohmann::ordered_json::array();
  for (int i = 0; i < job.free_gains.size(); ++i) {
    const GainSpec& s = job.free_gains.specs()[static_cast<std::size_t>(i)];
    free.push_back({{"name", s.name},
                    {"lower", s.lower},
                    {"upper", s.upper},
                    {"scale", s.scale == GainScale::kLog ? "log" : "linear"},
                    {"reference", s.default_value},
                    {"unit", s.unit}});
  }
  nlohmann::ordered_json objectives = nlohmann::ordered_json::array();
  for (const ObjectiveSpec& o : job.objectives) {
    objectives.push_back({{"metric", to_string(o.metric)},
                          {"aggregate", to_string(o.how)},
                          {"scale", o.log_scale ? "log" : "linear"}});
  }
  nlohmann::ordered_json constraints = nlohmann::ordered_json::array();
  for (const ConstraintSpec& c : job.constraints) {
    constraints.push_back(
        {{"metric", to_string(c.metric)}, {"aggregate", to_string(c.how)}, {"max", c.limit}});
  }
  nlohmann::ordered_json scenarios = nlohmann::ordered_json::array();
  for (const BatchJob& j : job.scenario_set.jobs)
    scenarios.push_back({{"index", j.index}, {"labels", j.scenario.description}});
  nlohmann::ordered_json runs = nlohmann::ordered_json::array();
  for (const TuningRun& run : r.runs) {
    nlohmann::ordered_json one = {{"id", run.id},
                                  {"role", run.role},
                                  {"t", run.t},
                                  {"algorithm", run.algorithm},
                                  {"budget", run.budget},
                                  {"evaluations", run.evaluations},
                                  {"answered", run.answered},
                                  {"best_value", number_or_null(run.best_value)},
                                  {"best_evaluation", run.best_evaluation},
                                  {"message", run.message}};
    if (job.objectives.size() > 2 && !run.position.empty()) one["position"] = run.position;
    runs.push_back(one);
  }
  nlohmann::ordered_json evaluations = nlohmann::ordered_json::array();
  int feasible = 0;
  for (const Evaluation& e : r.archive) {
    evaluations.push_back(evaluation_to_json(job, e));
    feasible += e.feasible;
  }
  double evaluated_time = 0.0;
  for (const Evaluation& e : r.archive) evaluated_time += e.wall_time_s;
  const int fresh = static_cast<int>(r.archive.size()) - r.replayed;
  nlohmann::ordered_json doc = {
      {"schema_version", kResultsSchemaVersion},
      {"kind", "tune"},
      {"context", context},
      {"job",
       {{"name", job.name},
        {"description", job.description},
        {"file", job.source_file},
        {"fingerprint", job.fingerprint},
        {"controller", job.controller_type},
        {"reference_gains", all_gains_json(job.reference_gains)},
        {"free_gains", free},
        {"objectives", objectives},
        {"constraints", constraints},
        {"budget",
         {{"evaluations", job.budget.evaluations}, {"wall_time_s", job.budget.wall_time_s}}},
        {"search",
         {{"algorithm", to_string(job.search.algorithm)},
          {"local_algorithm", to_string(job.search.local_algorithm)},
          {"scalarization",
           scalarization_names()[static_cast<std::size_t>(job.search.scalarization)]},
          {"front_points", job.search.front_points},
          {"population", job.search.population},
          {"population_share", job.search.population_share},
          {"reuse_budget", job.search.reuse_budget}}},
        {"seed", job.seed},
        {"trials", to_string(job.trials)},
        {"scenario_set",
         {{"name", job.scenario_set.name},
          {"file", job.scenario_set.source_file},
          {"scenarios", scenarios}}}}},
      {"complete", r.complete},
      {"wall_time_exhausted", r.wall_time_exhausted},
      {"wall_time_s", r.wall_time_s},
      {"evaluations_count", r.archive.size()},
      {"feasible_count", feasible},
      {"replayed_count", r.replayed},
      {"archive_hits", r.archive_hits},
      {"evaluations_per_s", r.wall_time_s > 0.0 && fresh > 0 ? fresh / r.wall_time_s : 0.0},
      {"mean_evaluation_s",
       r.archive.empty() ? 0.0 : evaluated_time / static_cast<double>(r.archive.size())},
      {"reference_point", objectives_json(r.reference_point)},
      {"reference_point_scaled", objectives_json(r.scaled_reference_point)},
      {"hypervolume", r.hypervolume},
      {"hypervolume_raw", r.hypervolume_raw},
      {"hypervolume_history", r.hypervolume_history},
      {"front", r.front},
      {"points",
       {{"reference", point_json(job, r, r.reference)},
        {"knee", point_json(job, r, r.knee)},
        {"most_accurate", point_json(job, r, r.most_accurate)},
        {"most_frugal", point_json(job, r, r.most_frugal)}}},
      {"points_scenario_file", points_file},
      {"runs", runs},
      {"evaluations", evaluations}};
  // Three objectives: the third's best front point beside the first two's.
  if (job.objectives.size() > 2) {
    doc["points"]["best_objective_2"] =
        point_json(job, r, r.best_of.size() > 2 ? r.best_of[2] : -1);
  }
  return doc;
}

nlohmann::json chosen_points_scenario(const TuningJob& job, const TuningResult& r) {
  nlohmann::json doc = nlohmann::json::parse(job.scenario_set.jobs.front().document);
  doc["name"] = job.name + "_points";
  doc["description"] =
      fmt::format("Chosen points of tuning job {} ({}) on scenario 0 of its set ({}).", job.name,
                  job.controller_type, job.scenario_set.jobs.front().scenario.description);
  nlohmann::json controllers = nlohmann::json::array();
  const Evaluator evaluator(job);
  std::vector<std::pair<const char*, int>> chosen = {{"reference", r.reference},
                                                     {"knee", r.knee},
                                                     {"most_accurate", r.most_accurate},
                                                     {"most_frugal", r.most_frugal}};
  if (r.best_of.size() > 2) chosen.emplace_back("best_objective_2", r.best_of[2]);
  for (const auto& [name, index] : chosen) {
    if (index < 0) continue;
    const GainVector g = evaluator.gains_at(r.archive[static_cast<std::size_t>(index)].x);
    controllers.push_back({{"name", name},
                           {"type", job.controller_type},
                           {"gains", nlohmann::json(all_gains_json(g))}});
  }
  doc["controllers"] = controllers;
  // One learning law per scenario: with learning parameters tuned, every controller of the
  // file learns with the knee's (the reference's when there is no knee).
  const int learning_point = r.knee >= 0 ? r.knee : r.reference;
  if (learning_point >= 0) {
    const nlohmann::ordered_json l =
        free_learning_json(job, r.archive[static_cast<std::size_t>(learning_point)].x);
    if (!l.empty()) {
      std::vector<std::string> values;
      for (auto it = l.begin(); it != l.end(); ++it) {
        doc["learning"][it.key()] = it.value();
        values.push_back(fmt::format("{} {:.6g}", it.key(), it.value().get<double>()));
      }
      doc["description"] = doc["description"].get<std::string>() +
                           fmt::format(" Every controller learns with the {} point's learning {}.",
                                       r.knee >= 0 ? "knee" : "reference", fmt::join(values, ", "));
    }
  }
  return doc;
}

}  // namespace feedtune
