#include "io/study_json.h"

#include "io/json_reader.h"
#include "io/scenario_json.h"
#include "io/text_file.h"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace feedtune {

std::string fingerprint(const std::string& text) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const char c : text) {
    h ^= static_cast<std::uint8_t>(c);
    h *= 1099511628211ULL;
  }
  return fmt::format("{:016x}", h);
}

namespace {

// Factors in expansion order (the last varies fastest). Controllers are their own kind of
// entry; the others are partial scenarios merged into the base.
const std::vector<std::string> kFactors = {"plants",  "disturbances", "trajectories",
                                           "sensors", "controllers",  "seeds"};

struct FactorEntry {
  std::string name;
  nlohmann::json patch;  // scenario keys to merge (or the controller, or the seed)
};

// Merges `patch` into `doc`: objects recursively, "disturbances" lists appended, the rest
// replaced.
void merge(nlohmann::json& doc, const nlohmann::json& patch) {
  for (auto it = patch.begin(); it != patch.end(); ++it) {
    if (it.key() == "disturbances" && doc.contains("disturbances") &&
        doc["disturbances"].is_array() && it->is_array()) {
      for (const auto& d : *it) doc["disturbances"].push_back(d);
    } else if (it->is_object() && doc.contains(it.key()) && doc[it.key()].is_object()) {
      merge(doc[it.key()], *it);
    } else {
      doc[it.key()] = *it;
    }
  }
}

std::vector<FactorEntry> read_factor(const nlohmann::json& root, const std::string& factor,
                                     const std::string& file, const std::string& prefix) {
  std::vector<FactorEntry> entries;
  if (!root.contains(factor)) {
    entries.push_back(FactorEntry{factor == "seeds" ? "1" : "base", nlohmann::json::object()});
    if (factor == "seeds") entries.back().patch = {{"seed", 1}};
    return entries;
  }
  const nlohmann::json& list = root.at(factor);
  const std::string pointer = prefix + "/" + factor;
  if (!list.is_array() || list.empty())
    throw InputError(file, pointer, describe(list), "expected a non-empty array");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string p = fmt::format("{}/{}", pointer, i);
    if (factor == "seeds") {
      if (!list[i].is_number_integer() || list[i].get<long long>() < 0) {
        throw InputError(file, p, describe(list[i]), "expected an integer >= 0");
      }
      const std::string seed = std::to_string(list[i].get<long long>());
      for (const FactorEntry& other : entries) {
        if (other.name == seed)
          throw InputError(file, p, seed, "seeds must be unique (a repeated seed repeats a job)");
      }
      entries.push_back(FactorEntry{seed, {{"seed", list[i]}}});
      continue;
    }
    if (!list[i].is_object()) throw InputError(file, p, describe(list[i]), "expected an object");
    if (!list[i].contains("name") || !list[i]["name"].is_string()) {
      throw InputError(file, p + "/name", "", "every factor entry needs a string name");
    }
    FactorEntry e{list[i]["name"].get<std::string>(), list[i]};
    for (const FactorEntry& other : entries) {
      if (other.name == e.name)
        throw InputError(file, p + "/name", describe(list[i]["name"]), "names must be unique");
    }
    if (factor == "controllers") {
      e.patch = {{"controllers", nlohmann::json::array({list[i]})}};
    } else {
      e.patch.erase("name");
      if (e.patch.contains("controllers")) {
        throw InputError(file, p + "/controllers", "",
                         "controllers belong in the controllers factor");
      }
    }
    entries.push_back(std::move(e));
  }
  return entries;
}

}  // namespace

Study load_study(const std::string& path) {
  return as_input_error(path, [&]() -> Study {
    const std::string text = read_text_file(path, "the study");
    const nlohmann::json root = parse_json_text(text, path);
    const std::string base_dir = std::filesystem::path(path).parent_path().string();
    StudySource source;
    source.file = path;
    source.base_dir = base_dir.empty() ? "." : base_dir;
    source.fingerprint = fingerprint(text);
    source.default_name = std::filesystem::path(path).stem().string();
    return parse_study(root, source);
  });
}

Study parse_study(const nlohmann::json& root, const StudySource& source) {
  const std::string& path = source.file;
  const std::string& prefix = source.pointer;
  JsonReader r(root, prefix, path);
  Study study;
  study.source_file = path;
  study.fingerprint = source.fingerprint;
  study.name = r.file_name("name", source.default_name);
  r.string("description", "");
  nlohmann::json base = nlohmann::json::object();
  if (r.has("base")) base = r.object("base").value();
  if (base.contains("controllers")) r.fail("base", "controllers belong in the controllers factor");
  if (!base.contains("disturbances")) base["disturbances"] = nlohmann::json::array();

  std::vector<std::vector<FactorEntry>> entries;
  for (const std::string& f : kFactors) {
    if (r.has(f)) r.array(f);
    entries.push_back(read_factor(root, f, path, prefix));
  }
  if (!root.contains("controllers")) r.fail("controllers", "a study needs at least one controller");

  // Paired factors advance together instead of being crossed.
  std::vector<std::string> paired;
  if (r.has("pair")) {
    const nlohmann::json& pair = r.array("pair");
    for (std::size_t i = 0; i < pair.size(); ++i) {
      const std::string p = fmt::format("{}/pair/{}", prefix, i);
      if (!pair[i].is_string() || std::find(kFactors.begin(), kFactors.end(),
                                            pair[i].get<std::string>()) == kFactors.end()) {
        throw InputError(path, p, describe(pair[i]),
                         fmt::format("expected one of: {}", fmt::join(kFactors, ", ")));
      }
      paired.push_back(pair[i].get<std::string>());
    }
    if (paired.size() < 2) r.fail("pair", "list at least two factors to pair");
    std::size_t length = 0;
    for (const std::string& f : paired) {
      const std::size_t n =
          entries[static_cast<std::size_t>(std::find(kFactors.begin(), kFactors.end(), f) -
                                           kFactors.begin())]
              .size();
      if (length == 0) length = n;
      if (n != length)
        r.fail("pair",
               fmt::format("paired factors must have equal lengths ({} has {}, expected {})", f, n,
                           length));
    }
  }
  std::vector<nlohmann::json> excludes;
  if (r.has("exclude")) {
    const nlohmann::json& ex = r.array("exclude");
    for (std::size_t i = 0; i < ex.size(); ++i) {
      if (!ex[i].is_object())
        throw InputError(path, fmt::format("{}/exclude/{}", prefix, i), describe(ex[i]),
                         "expected an object of factor: name");
      if (ex[i].empty()) {
        throw InputError(path, fmt::format("{}/exclude/{}", prefix, i), "{}",
                         "an empty exclusion would exclude every job: name factor entries");
      }
      for (auto it = ex[i].begin(); it != ex[i].end(); ++it) {
        const auto factor = std::find(kFactors.begin(), kFactors.end(), it.key());
        if (factor == kFactors.end() || !it->is_string()) {
          throw InputError(
              path, fmt::format("{}/exclude/{}/{}", prefix, i, it.key()), describe(*it),
              fmt::format("expected a factor ({}) with an entry name", fmt::join(kFactors, ", ")));
        }
        // An exclusion naming no entry excludes nothing: a typo, not a no-op.
        const std::vector<FactorEntry>& list =
            entries[static_cast<std::size_t>(factor - kFactors.begin())];
        std::vector<std::string> names;
        for (const FactorEntry& e : list) names.push_back(e.name);
        if (std::find(names.begin(), names.end(), it->get<std::string>()) == names.end()) {
          throw InputError(path, fmt::format("{}/exclude/{}/{}", prefix, i, it.key()),
                           describe(*it),
                           fmt::format("names no entry of {} (its entries: {})", it.key(),
                                       fmt::join(names, ", ")));
        }
      }
      excludes.push_back(ex[i]);
    }
  }
  r.finish();

  // Expansion: an odometer over the factors (the last varies fastest), where all paired
  // factors share the digit of the first of them in expansion order.
  std::size_t leader = kFactors.size();
  for (std::size_t f = 0; f < kFactors.size() && leader == kFactors.size(); ++f) {
    if (std::find(paired.begin(), paired.end(), kFactors[f]) != paired.end()) leader = f;
  }
  std::vector<std::size_t> digit_of(kFactors.size());
  std::vector<std::size_t> digit_size;
  for (std::size_t f = 0; f < kFactors.size(); ++f) {
    const bool is_paired = std::find(paired.begin(), paired.end(), kFactors[f]) != paired.end();
    if (is_paired && f != leader) {
      digit_of[f] = digit_of[leader];
      continue;
    }
    digit_of[f] = digit_size.size();
    digit_size.push_back(entries[f].size());
  }
  // Every job is parsed and kept (scenario and document) before the batch starts, and job
  // indices are ints: refuse a cross product beyond kMaxStudyJobs before expanding it (the
  // product is formed in doubles, so it cannot overflow).
  double crossed = 1.0;
  for (std::size_t n : digit_size) crossed *= static_cast<double>(n);
  if (crossed > static_cast<double>(kMaxStudyJobs)) {
    std::size_t largest = 0;
    for (std::size_t f = 1; f < kFactors.size(); ++f) {
      if (entries[f].size() > entries[largest].size()) largest = f;
    }
    throw InputError(
        path, fmt::format("{}/{}", prefix, kFactors[largest]), "",
        fmt::format("the factors cross into {:.4g} jobs, more than {} (each is read and kept "
                    "before the batch starts): pair or exclude factors, or split the study",
                    crossed, kMaxStudyJobs));
  }
  std::size_t total = 1;
  for (std::size_t n : digit_size) total *= n;
  const std::string& base_dir = source.base_dir;
  std::vector<std::size_t> digits(digit_size.size(), 0);
  for (std::size_t cell = 0; cell < total; ++cell) {
    std::size_t rest = cell;
    for (std::size_t d = digit_size.size(); d-- > 0;) {
      digits[d] = rest % digit_size[d];
      rest /= digit_size[d];
    }
    BatchJob job;
    nlohmann::json doc = base;
    for (std::size_t f = 0; f < kFactors.size(); ++f) {
      const FactorEntry& e = entries[f][digits[digit_of[f]]];
      job.labels.emplace_back(kFactors[f], e.name);
      merge(doc, e.patch);
    }
    bool excluded = false;
    for (const nlohmann::json& ex : excludes) {
      bool all = true;
      for (auto it = ex.begin(); it != ex.end(); ++it) {
        for (const auto& [factor, name] : job.labels) {
          if (factor == it.key() && name != it->get<std::string>()) all = false;
        }
      }
      excluded = excluded || all;
    }
    if (excluded) continue;
    job.index = static_cast<int>(study.jobs.size());
    std::string label;
    for (const auto& [factor, name] : job.labels)
      label += (label.empty() ? "" : ", ") + factor + "=" + name;
    doc["name"] = fmt::format("{}_job{}", study.name, job.index);
    doc["description"] = label;
    if (doc.contains("trajectory") && doc["trajectory"].is_object() &&
        doc["trajectory"].value("kind", "") == "csv" && doc["trajectory"].contains("file") &&
        doc["trajectory"]["file"].is_string()) {
      // Make the job document runnable from anywhere: user-path files relative to the study.
      std::filesystem::path file = doc["trajectory"]["file"].get<std::string>();
      if (file.is_relative())
        doc["trajectory"]["file"] =
            (std::filesystem::absolute(base_dir) / file).lexically_normal().string();
    }
    const std::string where = fmt::format("{} (job {}: {})", path, job.index, label);
    job.scenario = parse_scenario(doc, where, base_dir);
    // A batch or tuning record keeps the chattering figure, not the PSDs (the job's document,
    // rerun by `simulate`, still gives them).
    job.scenario.options.metrics.spectra = false;
    job.document = doc.dump();
    study.jobs.push_back(std::move(job));
  }
  if (study.jobs.empty())
    throw InputError(path, prefix + "/exclude", "", "every job of the study is excluded");
  study.factors = kFactors;
  for (const std::string& f : kFactors) {
    if (f != "plants" && f != "seeds") study.group_factors.push_back(f);
  }
  return study;
}

}  // namespace feedtune
