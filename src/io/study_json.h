#pragma once
// Study files (format: scenarios/README.md, "Studies"): a base scenario and factor lists
// that expand to a matrix of jobs, each a complete scenario with one controller.

#include "batch/study.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

/// The most jobs a study's factors may cross into (before exclusions): every job is read and
/// kept, scenario and document (a few KB each), before the batch starts.
inline constexpr std::size_t kMaxStudyJobs = 1'000'000;

/// Reads a study and expands and validates every job before anything runs. Throws
/// InputError: for the study's own keys with their JSON pointer; for a job that does not make
/// a valid scenario, naming the job and its factor labels, then the field in the job's
/// scenario document.
Study load_study(const std::string& path);

/// Where a study's JSON came from: a file of its own, or an object inside another file (a
/// tuning job's scenario set) at a JSON pointer.
struct StudySource {
  std::string file;            ///< named in every error
  std::string pointer;         ///< JSON pointer of the study object in `file` ("" for the root)
  std::string base_dir = ".";  ///< relative user-path files are resolved here
  std::string fingerprint;     ///< of the input text, for checkpoints
  std::string default_name;    ///< when the study has no "name"
};

/// load_study on an already-read JSON object.
Study parse_study(const nlohmann::json& root, const StudySource& source);

/// FNV-1a 64-bit hash, hex: stable across runs and machines.
std::string fingerprint(const std::string& text);

}  // namespace feedtune
