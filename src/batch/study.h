#pragma once
// A study as the batch engine and the tuner take it: a named matrix of validated jobs, each a
// complete scenario with one controller, and the factors that crossed into it. Reading one from
// its file is io/study_json.h's business (format: scenarios/README.md, "Studies").

#include "batch/engine.h"

#include <string>
#include <vector>

namespace feedtune {

struct Study {
  std::string name;
  std::string source_file;
  std::string fingerprint;                 ///< hash of the study file's content (checkpoints)
  std::vector<std::string> factors;        ///< factor names in expansion order
  std::vector<std::string> group_factors;  ///< factors that define a summary group
  std::vector<BatchJob> jobs;
};

}  // namespace feedtune
