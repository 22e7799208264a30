#pragma once
// Batch results: per-job records (also the checkpoint lines), group statistics, the results
// document, the flat CSV, and the append-only checkpoint file.

#include "batch/engine.h"
#include "io/checkpoint.h"
#include "io/study_json.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

/// One job's record: index, labels, status, reason, end time, seed, metrics, and the job's
/// scenario document (enough to rerun it alone with `feedtune simulate`). "wall_time_s" is the
/// only field that depends on the machine's load.
nlohmann::ordered_json job_record(const BatchJob& job, const JobResult& result);

/// The batch headline metrics (metrics/metric_registry.h, batch_headline) of a record, in
/// registry order: the columns of groups and CSV. NaN where absent (a failed run, no contour);
/// the record may come back from a checkpoint (read through io/results_json.h metric_from_json).
std::vector<double> headline(const nlohmann::ordered_json& record);

/// The results document: schema_version, kind "batch", context, study, complete flag,
/// jobs (by index; missing ones are null while incomplete), and groups: per combination of the
/// study's group factors, over plants and seeds, the count of feasible runs and the mean,
/// worst and 90th percentile of each headline metric over the feasible ones.
nlohmann::ordered_json batch_results_json(const Study& study, const std::vector<nlohmann::ordered_json>& records,
                                          const nlohmann::ordered_json& context, bool complete);

/// One row per finished job: index, labels, status, reason, headline metrics.
std::string batch_csv(const Study& study, const std::vector<nlohmann::ordered_json>& records);

/// The group rows of a results document as a text table.
std::string batch_table(const nlohmann::ordered_json& results);

/// The study's checkpoint (io/checkpoint.h): header naming the study fingerprint, then one
/// job record per line.
class Checkpoint {
 public:
  /// Opens `path`. With `resume`, reads the finished records (dropping a torn last line and
  /// refusing a checkpoint of another study); otherwise starts a new file.
  /// Throws std::runtime_error on I/O failure, InputError for a foreign checkpoint.
  Checkpoint(const std::string& path, const Study& study, bool resume);

  /// Records read back on resume, by job index (null where not finished).
  const std::vector<nlohmann::ordered_json>& resumed() const { return resumed_; }
  void append(const nlohmann::ordered_json& record) { file_.append(record); }
  /// Deletes the file (after the final results are safely written).
  void remove() { file_.remove(); }

 private:
  JsonlCheckpoint file_;
  std::vector<nlohmann::ordered_json> resumed_;
};

}  // namespace feedtune
