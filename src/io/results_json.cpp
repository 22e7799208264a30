#include "io/results_json.h"

#include <Eigen/Core>
#include <fmt/format.h>
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <limits>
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

const char* block_name(RecordBlock block) {
  switch (block) {
    case RecordBlock::kContour:
      return "contour";
    case RecordBlock::kTotal:
      return "total";
    case RecordBlock::kBallbar:
      return "ballbar";
    case RecordBlock::kNone:
      break;
  }
  return nullptr;
}

const char* block_key(Metric metric) { return metric_info(metric).block_key; }

// The contour block's statistics are named as the contour metrics; its approximations reuse
// the names inside their own objects.
nlohmann::ordered_json contour_error_json(const ErrorStats& s) {
  return {{block_key(Metric::kMeanContourErrorUm), s.mean_abs * kMicrometresPerMetre},
          {block_key(Metric::kRmsContourErrorUm), s.rms * kMicrometresPerMetre},
          {block_key(Metric::kMaxContourErrorUm), s.max_abs * kMicrometresPerMetre}};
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
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    // A run-level metric's per-channel number, in the metric's unit, under the registry's key.
    const auto put = [&](Metric metric) {
      const MetricInfo& info = metric_info(metric);
      j[info.channel_key] = info.channel_value(a) * info.scale;
    };
    put(Metric::kMeanAbsErrorUm);
    put(Metric::kRmsErrorUm);
    put(Metric::kMaxAbsErrorUm);
    j["axis"] = a.channel.empty() ? std::string(axis_name(i)) : a.channel;
    put(Metric::kConvergenceTimeS);
    j["convergence_band_um"] = a.convergence_band_m * kMicrometresPerMetre;
    put(Metric::kEnergyNetJ);
    put(Metric::kEnergyCopperJ);
    j["energy_mechanical_j"] = a.energy.mechanical;
    put(Metric::kEnergyNoRegenJ);
    j["energy_ideal_j"] = a.energy.ideal;
    put(Metric::kEnergyExcessJ);
    j["work_viscous_j"] = a.energy.viscous;
    j["work_coulomb_j"] = a.energy.coulomb;
    j["work_disturbance_j"] = a.energy.disturbance;
    j["kinetic_energy_change_j"] = a.energy.kinetic_change;
    put(Metric::kControlTotalVariationN);
    j["control_hf_energy_n2s"] = a.control_hf_energy_n2s;
    put(Metric::kPeakForceN);
    put(Metric::kSaturationTimeS);
    put(Metric::kChatterBandPowerN2);
    if (a.has_step) {
      const StepMetrics& s = a.step;
      j["move_um"] = s.move_m * kMicrometresPerMetre;
      j["rise_time_s"] = s.rise_time_s;
      put(Metric::kOvershootPercent);
      put(Metric::kSettlingTimeS);
      put(Metric::kSettlingTimeBandS);
      j["settled_2pct"] = s.settled_2pct;
      j["settled_band"] = s.settled_band;
      j["steady_state_error_um"] = s.steady_state_error_m * kMicrometresPerMetre;
      j["max_following_error_um"] = s.max_following_error_m * kMicrometresPerMetre;
    }
    if (a.has_loop) {
      j["closed_loop_stable"] = a.closed_loop_stable;
      put(Metric::kSensitivityPeakDb);  // null when unstable (infinite)
      j["sensitivity_peak_hz"] = a.sensitivity_peak_hz;
      j["modulus_margin"] = std::pow(10.0, -a.sensitivity_peak_db / 20.0);
    }
    nlohmann::ordered_json signals = nlohmann::ordered_json::object();
    for (const SignalStats& s : a.signals) {
      signals[s.name] = {{"rms", s.rms}, {"max_abs", s.max_abs}, {"final", s.final_value}};
    }
    j["controller_signals"] = signals;
    axes.push_back(j);
  }
  nlohmann::ordered_json out = {{"samples", m.samples}, {"duration_s", m.duration_s}, {"axes", axes}};
  if (m.has_contour) {
    nlohmann::ordered_json c = contour_error_json(m.contour.exact);
    c["convergence_time_s"] = m.contour.convergence_time_s;
    c["tangential_approximation"] = contour_error_json(m.contour.tangential);
    c["circular_approximation"] = contour_error_json(m.contour.circular);
    out[block_name(RecordBlock::kContour)] = c;
  }
  if (m.has_ballbar) {
    const BallbarMetrics& b = m.ballbar;
    nlohmann::ordered_json spikes = nlohmann::ordered_json::array();
    for (const ReversalSpike& s : b.spikes) {
      spikes.push_back({{"time_s", s.time_s},
                        {"angle_deg", s.angle_deg},
                        {"reversing_axis", s.axis},
                        {"peak_um", s.peak_m * kMicrometresPerMetre},
                        {"duration_s", s.duration_s}});
    }
    out[block_name(RecordBlock::kBallbar)] = {
        {block_key(Metric::kCircularityUm), b.circularity_m * kMicrometresPerMetre},
        {"min_radial_deviation_um", b.min_radial_m * kMicrometresPerMetre},
        {"max_radial_deviation_um", b.max_radial_m * kMicrometresPerMetre},
        {"mean_radial_deviation_um", b.mean_radial_m * kMicrometresPerMetre},
        {"reversal_spikes", spikes}};
  }
  double ideal = 0.0;
  for (const AxisMetrics& a : m.axes) ideal += a.energy.ideal;
  const double net = metric_value(Metric::kEnergyNetJ, m);
  // The total excess is net - ideal of the totals (equal to the registry's sum of the
  // channels' excess up to rounding; kept as written since results were first published).
  out[block_name(RecordBlock::kTotal)] = {
      {block_key(Metric::kEnergyNetJ), net},
      {block_key(Metric::kEnergyCopperJ), metric_value(Metric::kEnergyCopperJ, m)},
      {block_key(Metric::kEnergyNoRegenJ), metric_value(Metric::kEnergyNoRegenJ, m)},
      {"energy_ideal_j", ideal},
      {block_key(Metric::kEnergyExcessJ), net - ideal},
      {"stored_energy_change_j", m.plant_energy.stored_change},
      {"internal_dissipation_j", m.plant_energy.internal_dissipation}};
  return out;
}

double metric_from_json(const nlohmann::ordered_json& metrics, Metric metric) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const auto number_at = [](const nlohmann::ordered_json& j, const char* key) {
    return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : kNaN;
  };
  if (!metrics.is_object()) return kNaN;
  const MetricInfo& info = metric_info(metric);
  if (info.block != RecordBlock::kNone) {
    const char* block = block_name(info.block);
    return metrics.contains(block) ? number_at(metrics[block], info.block_key) : kNaN;
  }
  if (!metrics.contains("axes")) return kNaN;
  double folded = kNaN;
  std::size_t channels = 0;
  for (const auto& a : metrics["axes"]) {
    const double v = number_at(a, info.channel_key);
    if (std::isnan(v)) continue;
    switch (info.fold) {
      case ChannelFold::kWorst:
        folded = channels == 0 ? v : std::max(folded, v);
        break;
      case ChannelFold::kSum:
        folded = channels == 0 ? v : folded + v;
        break;
      case ChannelFold::kRms:
        folded = channels == 0 ? v * v : folded + v * v;
        break;
      case ChannelFold::kContour:
      case ChannelFold::kBallbar:
        break;  // run-level metrics have a block
    }
    ++channels;
  }
  if (info.fold == ChannelFold::kRms && channels > 0)
    folded = std::sqrt(folded / static_cast<double>(channels));
  return folded;
}

nlohmann::ordered_json spectra_json(const RunMetrics& m) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const NamedSpectrum& s : m.spectra) {
    const bool per_channel = s.channel >= 0 && static_cast<std::size_t>(s.channel) < m.axes.size();
    const auto c = static_cast<std::size_t>(s.channel);
    nlohmann::ordered_json j = {{"signal", s.signal}};
    if (per_channel)
      j["axis"] = m.axes[c].channel.empty() ? std::string(axis_name(c)) : m.axes[c].channel;
    j["unit"] = s.unit;
    j["frequency_hz"] = s.spectrum.frequency_hz;
    j["density"] = s.spectrum.density;
    out.push_back(std::move(j));
  }
  return out;
}

nlohmann::ordered_json ballbar_polar_json(const RunMetrics& m) {
  nlohmann::ordered_json dr = nlohmann::ordered_json::array();
  for (const double r : m.ballbar.radial_m) dr.push_back(r * kMicrometresPerMetre);
  return {{"angle_deg", m.ballbar.angle_deg}, {"radial_deviation_um", dr}};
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
                                   {"metrics", metrics_to_json(run.summary.metrics)},
                                   {"spectra", spectra_json(run.summary.metrics)}};
    if (run.summary.metrics.has_ballbar)
      jrun["ballbar_polar"] = ballbar_polar_json(run.summary.metrics);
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
