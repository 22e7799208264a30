#include "io/batch_results.h"

#include "core/input_error.h"
#include "io/results_json.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <stdexcept>

namespace feedtune {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double number_at(const nlohmann::ordered_json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : kNaN;
}

double max_over_axes(const nlohmann::ordered_json& metrics, const char* key) {
  double worst = kNaN;
  if (!metrics.contains("axes")) return worst;
  for (const auto& a : metrics["axes"]) {
    const double v = number_at(a, key);
    if (!std::isnan(v)) worst = std::isnan(worst) ? v : std::max(worst, v);
  }
  return worst;
}

// Linear-interpolation percentile (the "linear" method of numpy) of sorted values.
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

const std::vector<std::pair<const char*, double Headline::*>>& headline_fields() {
  static const std::vector<std::pair<const char*, double Headline::*>> f = {
      {"rms_contour_error_um", &Headline::rms_contour_error_um},
      {"max_contour_error_um", &Headline::max_contour_error_um},
      {"mean_abs_error_um", &Headline::mean_abs_error_um},
      {"max_abs_error_um", &Headline::max_abs_error_um},
      {"energy_net_j", &Headline::energy_net_j},
      {"energy_excess_j", &Headline::energy_excess_j},
      {"convergence_time_s", &Headline::convergence_time_s},
      {"saturation_time_s", &Headline::saturation_time_s},
  };
  return f;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}
}  // namespace

nlohmann::ordered_json job_record(const BatchJob& job, const JobResult& result) {
  nlohmann::ordered_json labels = nlohmann::ordered_json::object();
  for (const auto& [factor, name] : job.labels) labels[factor] = name;
  const SimulationSummary& s = result.summary;
  nlohmann::ordered_json r = {
      {"index", job.index},
      {"labels", labels},
      {"controller", job.scenario.controllers.front().name},
      {"status", result.failed ? "failed" : to_string(s.status)},
      {"reason", s.reason},
      {"end_time_s", s.end_time_s},
      {"seed", job.scenario.options.seed},
      {"wall_time_s", s.wall_time_s},
      {"metrics", result.failed ? nlohmann::ordered_json() : metrics_to_json(s.metrics)},
      {"scenario", nlohmann::ordered_json::parse(job.document)},
  };
  if (!result.failed && !result.trials.empty()) r["trials"] = trials_to_json(result.trials);
  return r;
}

Headline headline(const nlohmann::ordered_json& record) {
  Headline h{kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
  if (!record.contains("metrics") || record["metrics"].is_null()) return h;
  const auto& m = record["metrics"];
  if (m.contains("contour")) {
    h.rms_contour_error_um = number_at(m["contour"], "rms_contour_error_um");
    h.max_contour_error_um = number_at(m["contour"], "max_abs_contour_error_um");
  }
  h.mean_abs_error_um = max_over_axes(m, "mean_abs_error_um");
  h.max_abs_error_um = max_over_axes(m, "max_abs_error_um");
  h.convergence_time_s = max_over_axes(m, "convergence_time_s");
  h.saturation_time_s = max_over_axes(m, "saturation_time_s");
  if (m.contains("total")) {
    h.energy_net_j = number_at(m["total"], "energy_net_j");
    h.energy_excess_j = number_at(m["total"], "energy_excess_j");
  }
  return h;
}

nlohmann::ordered_json batch_results_json(const Study& study, const std::vector<nlohmann::ordered_json>& records,
                                          const nlohmann::ordered_json& context, bool complete) {
  std::map<std::string, std::vector<const nlohmann::ordered_json*>> groups;
  std::vector<std::string> order;
  int finished = 0;
  for (std::size_t i = 0; i < records.size(); ++i) {
    const BatchJob& job = study.jobs[i];
    std::string key;
    for (const auto& [factor, name] : job.labels) {
      if (std::find(study.group_factors.begin(), study.group_factors.end(), factor) != study.group_factors.end()) {
        key += (key.empty() ? "" : ", ") + factor + "=" + name;
      }
    }
    if (!groups.count(key)) order.push_back(key);
    auto& g = groups[key];
    if (!records[i].is_null()) {
      g.push_back(&records[i]);
      ++finished;
    }
  }
  nlohmann::ordered_json jgroups = nlohmann::ordered_json::array();
  for (const std::string& key : order) {
    const auto& members = groups[key];
    nlohmann::ordered_json labels = nlohmann::ordered_json::object();
    // Labels of the group from its first job.
    for (std::size_t i = 0; i < records.size(); ++i) {
      std::string k;
      for (const auto& [factor, name] : study.jobs[i].labels) {
        if (std::find(study.group_factors.begin(), study.group_factors.end(), factor) != study.group_factors.end()) {
          k += (k.empty() ? "" : ", ") + factor + "=" + name;
        }
      }
      if (k == key) {
        for (const auto& [factor, name] : study.jobs[i].labels) {
          if (std::find(study.group_factors.begin(), study.group_factors.end(), factor) != study.group_factors.end()) labels[factor] = name;
        }
        break;
      }
    }
    int feasible = 0;
    std::vector<std::vector<double>> values(headline_fields().size());
    std::map<std::string, int> statuses;
    for (const auto* rec : members) {
      const std::string status = (*rec)["status"].get<std::string>();
      ++statuses[status];
      if (status != "completed") continue;
      ++feasible;
      const Headline h = headline(*rec);
      for (std::size_t f = 0; f < headline_fields().size(); ++f) {
        const double v = h.*(headline_fields()[f].second);
        if (!std::isnan(v)) values[f].push_back(v);
      }
    }
    nlohmann::ordered_json stats = nlohmann::ordered_json::object();
    for (std::size_t f = 0; f < headline_fields().size(); ++f) {
      const auto& v = values[f];
      if (v.empty()) continue;
      double sum = 0.0;
      for (double x : v) sum += x;
      stats[headline_fields()[f].first] = {{"mean", sum / static_cast<double>(v.size())},
                                           {"worst", *std::max_element(v.begin(), v.end())},
                                           {"p90", percentile(v, 0.9)}};
    }
    nlohmann::ordered_json jstatus = nlohmann::ordered_json::object();
    for (const auto& [status, count] : statuses) jstatus[status] = count;
    jgroups.push_back({{"labels", labels}, {"jobs", members.size()}, {"feasible", feasible},
                       {"statuses", jstatus}, {"stats", stats}});
  }
  nlohmann::ordered_json jobs = nlohmann::ordered_json::array();
  for (const auto& r : records) jobs.push_back(r);
  nlohmann::ordered_json ctx = context;
  std::vector<std::uint64_t> seeds;
  for (const BatchJob& j : study.jobs) {
    if (std::find(seeds.begin(), seeds.end(), j.scenario.options.seed) == seeds.end()) seeds.push_back(j.scenario.options.seed);
  }
  ctx["seeds"] = seeds;
  return {{"schema_version", kResultsSchemaVersion},
          {"kind", "batch"},
          {"context", ctx},
          {"study", {{"name", study.name}, {"file", study.source_file}, {"fingerprint", study.fingerprint},
                     {"factors", study.factors}, {"group_factors", study.group_factors},
                     {"jobs", study.jobs.size()}}},
          {"complete", complete},
          {"finished_jobs", finished},
          {"groups", jgroups},
          {"jobs", jobs}};
}

std::string batch_csv(const Study& study, const std::vector<nlohmann::ordered_json>& records) {
  std::string out = "index";
  for (const std::string& f : study.factors) out += "," + f;
  out += ",status,reason";
  for (const auto& [name, member] : headline_fields()) out += std::string(",") + name;
  out += "\n";
  for (const auto& r : records) {
    if (r.is_null()) continue;
    out += std::to_string(r["index"].get<int>());
    for (const std::string& f : study.factors) {
      out += ',';
      out += csv_field(r["labels"].value(f, std::string()));
    }
    out += fmt::format(",{},{}", r["status"].get<std::string>(), csv_field(r["reason"].get<std::string>()));
    const Headline h = headline(r);
    for (const auto& [name, member] : headline_fields()) {
      const double v = h.*member;
      out += std::isnan(v) ? std::string(",") : fmt::format(",{:.10g}", v);
    }
    out += "\n";
  }
  return out;
}

std::string batch_table(const nlohmann::ordered_json& results) {
  std::string out = fmt::format("{:<44} {:>7} {:>13} {:>13} {:>12} {:>11} {:>11}\n", "group", "ok/n",
                                "rms_cont_um", "worst_cont_um", "mean|e|_um", "energy_J", "excess_J");
  for (const auto& g : results["groups"]) {
    std::string label;
    for (auto it = g["labels"].begin(); it != g["labels"].end(); ++it) {
      if (it.value().get<std::string>() == "base") continue;
      if (!label.empty()) label += ' ';
      label += it.value().get<std::string>();
    }
    const auto& st = g["stats"];
    const auto stat = [&](const char* k, const char* which) {
      return st.contains(k) ? fmt::format("{:.4g}", st[k][which].get<double>()) : std::string("-");
    };
    out += fmt::format("{:<44} {:>7} {:>13} {:>13} {:>12} {:>11} {:>11}\n", label.substr(0, 44),
                       fmt::format("{}/{}", g["feasible"].get<int>(), g["jobs"].get<std::size_t>()),
                       stat("rms_contour_error_um", "mean"), stat("max_contour_error_um", "worst"),
                       stat("mean_abs_error_um", "mean"), stat("energy_net_j", "mean"), stat("energy_excess_j", "mean"));
  }
  return out;
}

Checkpoint::Checkpoint(const std::string& path, const Study& study, bool resume)
    : file_(path, "study_fingerprint", study.fingerprint, resume, {{"jobs", study.jobs.size()}}) {
  resumed_.assign(study.jobs.size(), nullptr);
  for (const nlohmann::ordered_json& record : file_.resumed()) {
    const int index = record.value("index", -1);
    if (index < 0 || index >= static_cast<int>(study.jobs.size())) continue;
    resumed_[static_cast<std::size_t>(index)] = record;
  }
}

}  // namespace feedtune
