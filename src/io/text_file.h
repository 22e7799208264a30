#pragma once
// Reading a whole input file (a log, a scenario) into memory in one read: a 20 MB log through a
// stringstream cost a fifth of an identification's run time in reallocations and page faults.

#include <string>

namespace feedtune {

/// The whole file at `path` in `text`; false when it cannot be opened or read.
[[nodiscard]] bool read_text_file(const std::string& path, std::string& text);

}  // namespace feedtune
