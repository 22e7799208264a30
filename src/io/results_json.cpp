#include "io/results_json.h"

#include <Eigen/Core>
#include <fmt/format.h>
#include <omp.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <stdexcept>

#ifndef FEEDTUNE_GIT_REVISION
#define FEEDTUNE_GIT_REVISION "unknown"
#endif
#ifndef FEEDTUNE_BUILD_TYPE
#define FEEDTUNE_BUILD_TYPE "unknown"
#endif
#ifndef FEEDTUNE_VERSION
#define FEEDTUNE_VERSION "unknown"
#endif

namespace feedtune {

namespace {

constexpr double kMicrometresPerMetre = 1e6;

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string host_name() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

nlohmann::ordered_json error_json(const ErrorStats& s, const std::string& what) {
  return {{"mean_abs_" + what + "_um", s.mean_abs * kMicrometresPerMetre},
          {"rms_" + what + "_um", s.rms * kMicrometresPerMetre},
          {"max_abs_" + what + "_um", s.max_abs * kMicrometresPerMetre}};
}

const char* axis_name(std::size_t i) {
  static const char* names[] = {"x", "y", "z", "w"};
  return names[i];
}

}  // namespace

const char* feedtune_version() { return FEEDTUNE_VERSION; }
const char* feedtune_git_revision() { return FEEDTUNE_GIT_REVISION; }
const char* feedtune_build_type() { return FEEDTUNE_BUILD_TYPE; }

nlohmann::ordered_json make_context(const nlohmann::ordered_json& extra) {
  nlohmann::ordered_json c = {
      {"date", utc_now()},
      {"host", host_name()},
      {"feedtune_version", FEEDTUNE_VERSION},
      {"git_revision", FEEDTUNE_GIT_REVISION},
      {"build_type", FEEDTUNE_BUILD_TYPE},
      {"compiler", fmt::format("{} {}",
#if defined(__clang__)
                               "clang",
#else
                               "gcc",
#endif
                               __VERSION__)},
      {"threads", omp_get_max_threads()},
      {"libraries",
       {{"eigen", fmt::format("{}.{}.{}", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION)},
        {"nlohmann_json", fmt::format("{}.{}.{}", NLOHMANN_JSON_VERSION_MAJOR, NLOHMANN_JSON_VERSION_MINOR,
                                      NLOHMANN_JSON_VERSION_PATCH)},
        {"fmt", fmt::format("{}", FMT_VERSION)}}},
  };
  for (auto it = extra.begin(); it != extra.end(); ++it) c[it.key()] = *it;
  return c;
}

nlohmann::ordered_json metrics_to_json(const RunMetrics& m) {
  nlohmann::ordered_json axes = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < m.axes.size(); ++i) {
    const AxisMetrics& a = m.axes[i];
    nlohmann::ordered_json j = error_json(a.tracking, "error");
    j["axis"] = a.channel.empty() ? std::string(axis_name(i)) : a.channel;
    j["convergence_time_s"] = a.convergence_time_s;
    j["convergence_band_um"] = a.convergence_band_m * kMicrometresPerMetre;
    j["energy_net_j"] = a.energy.net();
    j["energy_copper_j"] = a.energy.copper;
    j["energy_mechanical_j"] = a.energy.mechanical;
    j["energy_no_regen_j"] = a.energy.no_regen();
    j["energy_ideal_j"] = a.energy.ideal;
    j["energy_excess_j"] = a.energy.excess();
    j["work_viscous_j"] = a.energy.viscous;
    j["work_coulomb_j"] = a.energy.coulomb;
    j["work_disturbance_j"] = a.energy.disturbance;
    j["kinetic_energy_change_j"] = a.energy.kinetic_change;
    j["control_total_variation_n"] = a.control_total_variation_n;
    j["control_hf_energy_n2s"] = a.control_hf_energy_n2s;
    j["peak_force_n"] = a.peak_force_n;
    j["saturation_time_s"] = a.saturation_time_s;
    nlohmann::ordered_json signals = nlohmann::ordered_json::object();
    for (const SignalStats& s : a.signals) {
      signals[s.name] = {{"rms", s.rms}, {"max_abs", s.max_abs}, {"final", s.final_value}};
    }
    j["controller_signals"] = signals;
    axes.push_back(j);
  }
  nlohmann::ordered_json out = {{"samples", m.samples}, {"duration_s", m.duration_s}, {"axes", axes}};
  if (m.has_contour) {
    nlohmann::ordered_json c = error_json(m.contour.exact, "contour_error");
    c["convergence_time_s"] = m.contour.convergence_time_s;
    c["tangential_approximation"] = error_json(m.contour.tangential, "contour_error");
    c["circular_approximation"] = error_json(m.contour.circular, "contour_error");
    out["contour"] = c;
  }
  double net = 0.0, copper = 0.0, no_regen = 0.0, ideal = 0.0;
  for (const AxisMetrics& a : m.axes) {
    net += a.energy.net();
    copper += a.energy.copper;
    no_regen += a.energy.no_regen();
    ideal += a.energy.ideal;
  }
  out["total"] = {{"energy_net_j", net}, {"energy_copper_j", copper}, {"energy_no_regen_j", no_regen},
                  {"energy_ideal_j", ideal}, {"energy_excess_j", net - ideal},
                  {"stored_energy_change_j", m.plant_energy.stored_change},
                  {"internal_dissipation_j", m.plant_energy.internal_dissipation}};
  return out;
}

nlohmann::ordered_json learning_json(const LearningOptions& l) {
  return {{"law", l.law == LearningOptions::Law::kAsPublished ? "as_published" : "standard"},
          {"gain", l.gain},
          {"lead_samples", l.lead_samples},
          {"q_cutoff_hz", l.q_cutoff_hz}};
}

nlohmann::ordered_json trials_to_json(const std::vector<SimulationSummary>& trials) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (std::size_t t = 0; t < trials.size(); ++t) {
    out.push_back({{"trial", t + 1},
                   {"status", to_string(trials[t].status)},
                   {"reason", trials[t].reason},
                   {"end_time_s", trials[t].end_time_s},
                   {"metrics", metrics_to_json(trials[t].metrics)}});
  }
  return out;
}

nlohmann::ordered_json simulation_results_json(const Scenario& scenario, const std::vector<ScenarioRun>& runs,
                                       const nlohmann::ordered_json& context) {
  nlohmann::ordered_json ctx = context;
  ctx["seeds"] = {scenario.options.seed};
  nlohmann::ordered_json jruns = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const ScenarioRun& run = runs[i];
    const Controller& c = *scenario.controllers[i].controller;
    nlohmann::ordered_json gains = nlohmann::ordered_json::object();
    for (int g = 0; g < c.gains().size(); ++g) gains[c.gains().specs()[static_cast<std::size_t>(g)].name] = c.gains().value(g);
    nlohmann::ordered_json jrun = {{"controller", run.controller_name},
                                   {"controller_type", c.type()},
                                   {"gains", gains},
                                   {"status", to_string(run.summary.status)},
                                   {"reason", run.summary.reason},
                                   {"end_time_s", run.summary.end_time_s},
                                   {"seed", scenario.options.seed},
                                   {"wall_time_s", run.summary.wall_time_s},
                                   {"metrics", metrics_to_json(run.summary.metrics)}};
    if (!run.trials.empty()) {
      jrun["learning"] = scenario.controllers[i].learning;
      jrun["trials"] = trials_to_json(run.trials);
    }
    jruns.push_back(std::move(jrun));
  }
  return {{"schema_version", kResultsSchemaVersion},
          {"kind", "simulate"},
          {"context", ctx},
          {"scenario", {{"name", scenario.name}, {"file", scenario.source_file},
                        {"description", scenario.description},
                        {"trajectory", std::string(scenario.trajectory->name())},
                        {"plant", scenario.truth->model()},
                        {"sample_time_s", scenario.options.sample_time_s},
                        {"substeps", scenario.options.substeps},
                        {"trials", scenario.trials.trials},
                        {"learning", learning_json(scenario.trials.learning)}}},
          {"runs", jruns}};
}

std::string time_series_csv(const TimeSeries& series) {
  std::string out = fmt::format("{}\n", fmt::join(series.columns, ","));
  const std::size_t width = series.columns.size();
  for (std::int64_t r = 0; r < series.rows(); ++r) {
    const double* row = series.values.data() + static_cast<std::size_t>(r) * width;
    for (std::size_t c = 0; c < width; ++c) {
      out += c == 0 ? fmt::format("{:.9g}", row[c]) : fmt::format(",{:.12g}", row[c]);
    }
    out += '\n';
  }
  return out;
}

}  // namespace feedtune
