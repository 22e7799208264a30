#include "io/log_csv.h"

#include "core/input_error.h"
#include "identification/gantry_identify.h"
#include "io/csv_table.h"
#include "io/text_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>

namespace feedtune {

const char* to_string(PositionUnit unit) {
  switch (unit) {
    case PositionUnit::kMeter:
      return "m";
    case PositionUnit::kMillimeter:
      return "mm";
    case PositionUnit::kMicrometer:
      return "um";
    case PositionUnit::kCounts:
      return "counts";
  }
  return "unknown";
}

std::string validate(const LogFormat& format) {
  if (format.time_column.empty()) return "the time column name is empty";
  if (!(format.seconds_per_time_unit > 0.0) || !std::isfinite(format.seconds_per_time_unit)) {
    return fmt::format("seconds per time unit {} must be > 0", format.seconds_per_time_unit);
  }
  if (format.position_unit == PositionUnit::kCounts &&
      (!(format.encoder_resolution_m > 0.0) || !std::isfinite(format.encoder_resolution_m))) {
    return fmt::format(
        "positions in encoder counts need the encoder resolution in m per count (> 0), got {}",
        format.encoder_resolution_m);
  }
  if (!(format.interval_tolerance > 0.0 && format.interval_tolerance < 0.5)) {
    return fmt::format("interval tolerance {} must be in (0, 0.5)", format.interval_tolerance);
  }
  if (format.delimiter != 0 && format.delimiter != ',' && format.delimiter != ';' &&
      format.delimiter != '\t') {
    return "the delimiter must be ',', ';' or tab (or detected)";
  }
  if (format.minimum_samples < 3) {
    return fmt::format("minimum samples {} must be >= 3", format.minimum_samples);
  }
  for (const AxisColumns& a : format.axes) {
    if (a.axis.empty()) return "an axis has an empty name";
    if (!a.current.empty() && !a.force.empty()) {
      return fmt::format("axis {}: give either a force column or a current column, not both",
                         a.axis);
    }
    if (!a.current.empty() &&
        (!(a.force_constant_n_per_a > 0.0) || !std::isfinite(a.force_constant_n_per_a))) {
      return fmt::format("axis {}: a current column needs the force constant in N/A (> 0), got {}",
                         a.axis, a.force_constant_n_per_a);
    }
    if (std::count_if(format.axes.begin(), format.axes.end(),
                      [&](const AxisColumns& b) { return b.axis == a.axis; }) > 1) {
      return fmt::format("axis {} is listed twice", a.axis);
    }
  }
  return {};
}

namespace {

std::string location(std::size_t line, std::string_view column) {
  std::string s = "line " + std::to_string(line);
  if (!column.empty()) s += ", column " + std::string(column);
  return s;
}

double position_scale(const LogFormat& f) {
  switch (f.position_unit) {
    case PositionUnit::kMeter:
      return 1.0;
    case PositionUnit::kMillimeter:
      return 1e-3;
    case PositionUnit::kMicrometer:
      return 1e-6;
    case PositionUnit::kCounts:
      return f.encoder_resolution_m;
  }
  return 1.0;
}

// One mapped column: its index in the header and where its values go.
struct Mapped {
  std::string column;  ///< header name
  std::string name;    ///< what it holds, for errors
  std::size_t index = 0;
  std::vector<double>* target = nullptr;
  double scale = 1.0;
};

}  // namespace

MotionLog parse_motion_log(std::string_view text, const std::string& file,
                           const LogFormat& format) {
  if (const std::string err = validate(format); !err.empty()) {
    throw InputError(file, "", "", "log format: " + err);
  }
  MotionLog log;
  log.file = file;
  CsvReader csv(text, file, CsvDialect{format.delimiter, "--delimiter"});
  const std::size_t header_line = csv.header_line();
  const auto has = [&](const std::string& name) { return csv.find(name).has_value(); };

  std::vector<AxisColumns> axes = format.axes;
  if (axes.empty()) {
    for (const char* name : {"x", "y"}) {
      if (has(std::string("pos_") + name)) axes.push_back(AxisColumns{name, "", "", "", 0.0, ""});
    }
    if (axes.empty()) {
      throw InputError(
          file, location(header_line, ""), csv.header_list(),
          "no pos_x or pos_y column: name the axes' columns (--axes, --position-column)");
    }
  }

  std::vector<Mapped> mapped;
  std::vector<double> time;
  const auto require = [&](const std::string& name, const std::string& what,
                           std::vector<double>* target, double scale) {
    const std::optional<std::size_t> index = csv.find(name);
    if (!index) {
      throw InputError(
          file, location(header_line, ""), csv.header_list(),
          fmt::format("no column {} ({}) in the header", quote_for_message(name), what));
    }
    for (const Mapped& m : mapped) {
      if (m.index == *index) {
        throw InputError(file, location(header_line, name), quote_for_message(name),
                         fmt::format("column mapped twice (as {} and as {})", m.name, what));
      }
    }
    mapped.push_back(Mapped{name, what, *index, target, scale});
  };
  log.axes.resize(axes.size());
  require(format.time_column, "time", &time, format.seconds_per_time_unit);
  const double pscale = position_scale(format);
  for (std::size_t a = 0; a < axes.size(); ++a) {
    const AxisColumns& c = axes[a];
    AxisRecord& r = log.axes[a];
    r.axis = c.axis;
    r.position_column = !c.position.empty() ? c.position
                        : format.prefer_encoder_column && has("meas_" + c.axis)
                            ? "meas_" + c.axis
                            : "pos_" + c.axis;
    require(r.position_column, "position of axis " + c.axis, &r.position_m, pscale);
    if (!c.current.empty()) {
      require(c.current, "current of axis " + c.axis, &r.force_n, c.force_constant_n_per_a);
      r.force_constant_n_per_a = c.force_constant_n_per_a;
    } else {
      require(c.force.empty() ? "force_" + c.axis : c.force, "force of axis " + c.axis, &r.force_n,
              1.0);
    }
    if (!c.velocity.empty()) {
      require(c.velocity, "velocity of axis " + c.axis, &r.velocity_m_per_s, pscale);
    } else if (has("vel_" + c.axis)) {
      log.notes.push_back(fmt::format(
          "column vel_{0} not used: in `feedtune simulate` logs it is the true velocity, which a "
          "real machine does not measure (map it with --velocity-column {0}=vel_{0} to use it)",
          c.axis));
    }
  }

  std::vector<std::size_t> lines;
  for (Mapped& m : mapped) m.target->reserve(text.size() / (8 * csv.columns()) + 16);
  while (csv.next_row()) {
    for (const Mapped& m : mapped) m.target->push_back(m.scale * csv.number(m.index));
    lines.push_back(csv.line());
  }
  csv.require_rows();

  const std::size_t n = time.size();
  const std::string tname = format.time_column;
  for (std::size_t k = 1; k < n; ++k) {
    if (!(time[k] > time[k - 1])) {
      throw InputError(file, location(lines[k], tname),
                       fmt::format("{}", time[k] / format.seconds_per_time_unit),
                       fmt::format("time stamps must increase strictly (line {} has {})",
                                   lines[k - 1], time[k - 1] / format.seconds_per_time_unit));
    }
  }
  if (n >= 2) {
    std::vector<double> intervals(n - 1);
    for (std::size_t k = 1; k < n; ++k) intervals[k - 1] = time[k] - time[k - 1];
    std::vector<double> sorted = intervals;
    std::nth_element(sorted.begin(),
                     sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double ts = sorted[sorted.size() / 2];
    log.sample_time_s = ts;
    // The final row of a decimated simulator log comes less than one interval after the
    // previous one: drop it rather than reject the log.
    if (n >= 3 && intervals.back() < ts * (1.0 - format.interval_tolerance)) {
      log.notes.push_back(
          fmt::format("last row (line {}) dropped: it comes {:.6g} s after the previous "
                      "one, less than the sample interval {:.6g} s",
                      lines.back(), intervals.back(), ts));
      intervals.pop_back();
      time.pop_back();
      lines.pop_back();
      for (AxisRecord& r : log.axes) {
        r.position_m.pop_back();
        r.force_n.pop_back();
        if (!r.velocity_m_per_s.empty()) r.velocity_m_per_s.pop_back();
      }
    }
    for (std::size_t k = 0; k < intervals.size(); ++k) {
      if (std::abs(intervals[k] - ts) > format.interval_tolerance * ts) {
        throw InputError(
            file, location(lines[k + 1], tname),
            fmt::format("{}", time[k + 1] / format.seconds_per_time_unit),
            fmt::format(
                "irregular sampling: {:.6g} s after the previous row (line {}), but the log's "
                "sample interval is {:.6g} s (tolerance {:.3g}%): resample the log to a "
                "constant interval or split it at the gap",
                intervals[k], lines[k], ts, 100.0 * format.interval_tolerance));
      }
    }
  }
  if (static_cast<int>(time.size()) < format.minimum_samples) {
    throw InputError(
        file, "", fmt::format("{} samples", time.size()),
        fmt::format("too short: identification needs at least {} samples", format.minimum_samples));
  }
  log.time_s = std::move(time);
  log.lines = std::move(lines);
  return log;
}

MotionLog read_motion_log(const std::string& path, const LogFormat& format) {
  return parse_motion_log(read_text_file(path, "the log"), path, format);
}

LogFormat gantry_log_format() {
  LogFormat f;
  // The encoder readings of `feedtune simulate` logs (pos_ is the true position there).
  f.prefer_encoder_column = true;
  for (const char* carriage : kGantryCarriages) {
    AxisColumns a;
    a.axis = carriage;
    f.axes.push_back(a);
  }
  return f;
}

}  // namespace feedtune
