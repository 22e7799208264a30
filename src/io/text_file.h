#pragma once
// Reading a whole input file (a log, a scenario) into memory in one read: a 20 MB log through a
// stringstream cost a fifth of an identification's run time in reallocations and page faults.

#include <string>
#include <string_view>
#include <vector>

namespace feedtune {

/// The whole file at `path`: a regular file in one read, a pipe (`<(zcat log.gz)`) to its end.
/// Throws InputError(path, "", "", "cannot open <what>: <reason>") when it cannot be read, the
/// reason naming the class: no such file, it is a directory, permission denied, a path through a
/// file, or the system's message for anything else.
std::string read_text_file(const std::string& path, std::string_view what = "the file");

/// Every path read_text_file was asked to read in this process, in order: the inputs that a
/// command's outputs must never overwrite (io/output_files.h). Thread-safe.
std::vector<std::string> files_read();

}  // namespace feedtune
