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

// Linear-interpolation percentile (the "linear" method of numpy) of sorted values.
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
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

std::vector<double> headline(const nlohmann::ordered_json& record) {
  const auto& columns = batch_headline_metrics();
  std::vector<double> values(columns.size(), kNaN);
  if (!record.contains("metrics") || record["metrics"].is_null()) return values;
  for (std::size_t c = 0; c < columns.size(); ++c)
    values[c] = metric_from_json(record["metrics"], columns[c]);
  return values;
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
    const auto& columns = batch_headline_metrics();
    std::vector<std::vector<double>> values(columns.size());
    std::map<std::string, int> statuses;
    for (const auto* rec : members) {
      const std::string status = (*rec)["status"].get<std::string>();
      ++statuses[status];
      if (status != "completed") continue;
      ++feasible;
      const std::vector<double> h = headline(*rec);
      for (std::size_t f = 0; f < columns.size(); ++f) {
        if (!std::isnan(h[f])) values[f].push_back(h[f]);
      }
    }
    nlohmann::ordered_json stats = nlohmann::ordered_json::object();
    for (std::size_t f = 0; f < columns.size(); ++f) {
      const auto& v = values[f];
      if (v.empty()) continue;
      double sum = 0.0;
      for (double x : v) sum += x;
      stats[to_string(columns[f])] = {{"mean", sum / static_cast<double>(v.size())},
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
  for (const Metric metric : batch_headline_metrics()) out += "," + to_string(metric);
  out += "\n";
  for (const auto& r : records) {
    if (r.is_null()) continue;
    out += std::to_string(r["index"].get<int>());
    for (const std::string& f : study.factors) {
      out += ',';
      out += csv_field(r["labels"].value(f, std::string()));
    }
    out += fmt::format(",{},{}", r["status"].get<std::string>(), csv_field(r["reason"].get<std::string>()));
    for (const double v : headline(r))
      out += std::isnan(v) ? std::string(",") : fmt::format(",{:.10g}", v);
    out += "\n";
  }
  return out;
}

namespace {
// The table's metric columns: a group statistic of a headline metric under a short header.
struct TableColumn {
  Metric metric;
  const char* header;
  const char* stat;  ///< "mean", "worst" or "p90" (batch_results_json's group stats)
  int width;
};
constexpr TableColumn kTableColumns[] = {
    {Metric::kRmsContourErrorUm, "rms_cont_um", "mean", 13},
    {Metric::kMaxContourErrorUm, "worst_cont_um", "worst", 13},
    {Metric::kMeanAbsErrorUm, "mean|e|_um", "mean", 12},
    {Metric::kEnergyNetJ, "energy_J", "mean", 11},
    {Metric::kEnergyExcessJ, "excess_J", "mean", 11},
};
}  // namespace

std::string batch_table(const nlohmann::ordered_json& results) {
  std::string out = fmt::format("{:<44} {:>7}", "group", "ok/n");
  for (const TableColumn& c : kTableColumns) out += fmt::format(" {:>{}}", c.header, c.width);
  out += "\n";
  for (const auto& g : results["groups"]) {
    std::string label;
    for (auto it = g["labels"].begin(); it != g["labels"].end(); ++it) {
      if (it.value().get<std::string>() == "base") continue;
      if (!label.empty()) label += ' ';
      label += it.value().get<std::string>();
    }
    const auto& st = g["stats"];
    out +=
        fmt::format("{:<44} {:>7}", label.substr(0, 44),
                    fmt::format("{}/{}", g["feasible"].get<int>(), g["jobs"].get<std::size_t>()));
    for (const TableColumn& c : kTableColumns) {
      const std::string& k = to_string(c.metric);
      const std::string cell =
          st.contains(k) ? fmt::format("{:.4g}", st[k][c.stat].get<double>()) : std::string("-");
      out += fmt::format(" {:>{}}", cell, c.width);
    }
    out += "\n";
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
