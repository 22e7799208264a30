#pragma once
// Reading a whole input file (a log, a scenario) into memory in one read: a 20 MB log through a
// stringstream cost a fifth of an identification's run time in reallocations and page faults.

#include <string>
#include <vector>

namespace feedtune {

/// The whole file at `path` in `text`; false when it cannot be opened or read.
[[nodiscard]] bool read_text_file(const std::string& path, std::string& text);

/// Every path read_text_file was asked to read in this process, in order: the inputs that a
/// command's outputs must never overwrite (io/output_files.h). Thread-safe.
std::vector<std::string> files_read();

}  // namespace feedtune
