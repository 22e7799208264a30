#pragma once
// User paths from CSV files (scenarios/README.md, trajectory kind "csv"): read with the
// toolkit's one CSV reader (io/csv_table.h), the sampled points handed to make_user_path
// (trajectory/user_path.h), which knows no file format.

#include "io/csv_table.h"
#include "trajectory/trajectory.h"

#include <string>
#include <string_view>

namespace feedtune {

/// Parses a user path CSV text; `file` names it in errors. The header names columns t, x and y
/// (matched ignoring case; any order; other columns are ignored, but every row has the header's
/// field count), time in s, positions in m. Dialects as io/csv_table.h (delimiter detected
/// unless `dialect` gives one). Throws InputError naming the file and "line L, column C" (or
/// "line L" for the header) for a missing column, a bad number, a ragged row, time that does
/// not increase strictly, or fewer than 4 rows.
TrajectoryPtr parse_user_path(std::string_view text, const std::string& file,
                              const CsvDialect& dialect = {});

/// Reads and parses the file at `csv_file`; a missing file, a directory or an unreadable one
/// throws InputError too.
TrajectoryPtr load_user_path(const std::string& csv_file, const CsvDialect& dialect = {});

}  // namespace feedtune
