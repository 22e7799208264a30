#pragma once
// Reading recorded motion logs for identification (format: README "System identification").
//
// A log is a CSV: a header of column names, then one row per sample. Two kinds are read:
// the CSV that `feedtune simulate --log` writes (t, ref_x, pos_x, vel_x, force_x, command_x,
// ...; results/README.md) and logs from real machines, whose columns are mapped by name and
// whose units are converted here, at the edge: positions in m, mm, um or encoder counts (with
// the encoder resolution), force given directly in N or as motor current in A with a force
// constant in N/A, an optional velocity in the position unit per second.
//
// The text is read by the toolkit's one CSV reader (io/csv_table.h: delimiters ',' ';' or tab,
// detected or given, a UTF-8 BOM, quoted fields, CRLF; the dialects it refuses by name).
// Every sample needs a finite value in every mapped column. Rejected, with an InputError
// naming the file, "line L, column C", the value and the rule: a missing file, a directory, no
// header, a mapped column absent from the header or named twice, a row whose field count
// differs from the header's, an empty field (missing value), text that is not a number, a
// decimal comma, a number out of range, NaN or infinity, no data rows, time stamps that do not
// increase strictly, an interval that is not the log's sample interval (within a relative
// tolerance: gaps, irregular or jittery sampling), and a log shorter than a minimum number of
// samples. Handled, and reported in MotionLog::notes: blank lines and '#' comment lines are
// skipped anywhere; a last interval shorter than the sample interval (the final row
// `feedtune simulate --log-every N` always writes) is dropped.
//
// The force of row k is taken as the force applied over [t_k, t_k+1) (zero-order hold), as
// the simulator logs it; with --log-every N > 1 that no longer holds, so identify from logs
// written with --log-every 1.

#include "identification/motion_log.h"

#include <string>
#include <string_view>
#include <vector>

namespace feedtune {

enum class PositionUnit { kMeter, kMillimeter, kMicrometer, kCounts };

/// Where one axis's signals are in a log. Empty names take the defaults of `feedtune simulate`
/// logs: pos_<axis>, force_<axis>; velocity is read only when a column is named.
struct AxisColumns {
  std::string axis;      ///< axis name, for example "x"
  std::string position;  ///< default "pos_<axis>"
  std::string force;     ///< force column [N]; default "force_<axis>" unless `current` is set
  std::string current;   ///< current column [A], converted with force_constant_n_per_a
  double force_constant_n_per_a = 0.0;  ///< Ku [N/A], required (> 0) with `current`
  std::string velocity;  ///< optional measured velocity [position unit / s]; "" = not read
};

/// How to read a log. With `axes` empty the reader takes every axis x, y whose pos_<axis>
/// column exists (the simulator's layout).
struct LogFormat {
  std::string time_column = "t";
  double seconds_per_time_unit = 1.0;  ///< 1 (s), 1e-3 (ms), 1e-6 (us)
  PositionUnit position_unit = PositionUnit::kMeter;
  double encoder_resolution_m = 0.0;  ///< [m per count], required (> 0) with kCounts
  std::vector<AxisColumns> axes;
  char delimiter = 0;                ///< ',', ';' or '\t'; 0: detected from the header line
  double interval_tolerance = 0.01;  ///< relative deviation of an interval from the median
  int minimum_samples = 200;         ///< shorter logs are rejected
  /// An axis without a position column named reads meas_<axis> (the encoder reading of
  /// `feedtune simulate` logs) when the header has one, else pos_<axis>. Off: pos_<axis>.
  bool prefer_encoder_column = false;
};

/// Empty when the format is usable, else the first problem (units, force constants, ...).
std::string validate(const LogFormat& format);

/// Parses log text; `file` names it in errors. Throws InputError (see the file comment).
MotionLog parse_motion_log(std::string_view text, const std::string& file, const LogFormat& format);

/// Reads and parses a log file. Throws InputError for a missing or unreadable file too.
MotionLog read_motion_log(const std::string& path, const LogFormat& format);

/// The log format of a gantry's `feedtune simulate --log`: time `t`, axes x1, x2, y with
/// positions from meas_* (the encoders; pos_* in a log without them) [m] and force_* [N]
/// columns (every other column is ignored), the axes identify_gantry takes.
LogFormat gantry_log_format();

/// "m", "mm", "um", "counts".
const char* to_string(PositionUnit unit);

}  // namespace feedtune
