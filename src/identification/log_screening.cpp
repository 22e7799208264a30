#include "identification/log_screening.h"

#include "core/input_error.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

namespace feedtune {

namespace {

/// Jumps of one axis's positions, by the rule of the header.
void axis_jumps(const std::vector<double>& x, std::size_t axis, std::vector<PositionJump>& out) {
  const std::size_t n = x.size();
  if (n < 3) return;
  // steps[k] is the step into sample k (steps[0] unused).
  std::vector<double> steps(n, 0.0);
  double resolution = std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k < n; ++k) {
    steps[k] = std::abs(x[k] - x[k - 1]);
    if (steps[k] > 0.0) resolution = std::min(resolution, steps[k]);
  }
  if (!std::isfinite(resolution)) return;  // the axis never moves
  std::vector<double> sorted(steps.begin() + 1, steps.end());
  const auto q = static_cast<std::ptrdiff_t>(0.99 * static_cast<double>(sorted.size() - 1));
  std::nth_element(sorted.begin(), sorted.begin() + q, sorted.end());
  const double global = kJumpFactor * std::max(sorted[static_cast<std::size_t>(q)], resolution);
  const auto window = static_cast<std::size_t>(kJumpWindow);
  for (std::size_t k = 1; k < n; ++k) {
    if (!(steps[k] > global)) continue;
    double local = 0.0;
    const std::size_t first = k > window ? k - window : 1;
    const std::size_t last = std::min(n - 1, k + window);
    for (std::size_t j = first; j <= last; ++j) {
      if (j + 1 >= k && j <= k + 1) continue;  // the step and its two neighbours
      local = std::max(local, steps[j]);
    }
    const double bound = kJumpFactor * std::max(local, resolution);
    if (steps[k] > bound) out.push_back({axis, k, x[k] - x[k - 1], std::max(bound, global)});
  }
}

/// Samples [from, to) of `log` as a log of its own.
MotionLog piece(const MotionLog& log, std::size_t from, std::size_t to) {
  MotionLog p;
  p.sample_time_s = log.sample_time_s;
  const auto cut = [&](const auto& v) {
    using V = std::decay_t<decltype(v)>;
    if (v.empty()) return V{};
    return V(v.begin() + static_cast<std::ptrdiff_t>(from),
             v.begin() + static_cast<std::ptrdiff_t>(to));
  };
  p.time_s = cut(log.time_s);
  p.lines = cut(log.lines);
  for (const AxisRecord& a : log.axes) {
    AxisRecord r = a;
    r.position_m = cut(a.position_m);
    r.force_n = cut(a.force_n);
    r.velocity_m_per_s = cut(a.velocity_m_per_s);
    p.axes.push_back(std::move(r));
  }
  return p;
}

std::size_t line_of(const MotionLog& log, std::size_t sample) {
  return sample < log.lines.size() ? log.lines[sample] : sample + 2;  // header on line 1
}

}  // namespace

std::vector<PositionJump> find_position_jumps(const MotionLog& log) {
  std::vector<PositionJump> jumps;
  for (std::size_t a = 0; a < log.axes.size(); ++a) axis_jumps(log.axes[a].position_m, a, jumps);
  std::stable_sort(jumps.begin(), jumps.end(), [](const PositionJump& l, const PositionJump& r) {
    return l.sample < r.sample;
  });
  return jumps;
}

ScreenedLog screen_log(const MotionLog& log, bool drop, int minimum_samples) {
  ScreenedLog out;
  const std::vector<PositionJump> jumps = find_position_jumps(log);
  out.jumps = static_cast<int>(jumps.size());
  if (jumps.empty()) {
    out.pieces.push_back(log);
    return out;
  }
  if (!drop) {
    const PositionJump& j = jumps.front();
    const AxisRecord& a = log.axes[j.axis];
    const std::size_t line = line_of(log, j.sample);
    throw InputError(
        log.file,
        fmt::format("line {}, column {}", line,
                    a.position_column.empty() ? "pos_" + a.axis : a.position_column),
        fmt::format("{:g} m", a.position_m[j.sample]),
        fmt::format("position jump of {:.4g} m from the previous sample (line {}), more than {:g} "
                    "times both the log's 99th-percentile step and the largest step within {} "
                    "samples around it ({:.4g} m): no motion explains it ({} such jump(s) in the "
                    "log); fix the log, or drop such samples with --drop-outliers",
                    j.step_m, line_of(log, j.sample - 1), kJumpFactor, kJumpWindow, j.threshold_m,
                    jumps.size()));
  }
  std::vector<std::size_t> cuts = {0};
  for (const PositionJump& j : jumps) {
    if (j.sample != cuts.back()) cuts.push_back(j.sample);
  }
  cuts.push_back(static_cast<std::size_t>(log.samples()));
  std::vector<std::string> dropped;
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
    const std::size_t from = cuts[i], to = cuts[i + 1];
    const std::string lines = fmt::format("lines {}-{}", line_of(log, from), line_of(log, to - 1));
    if (static_cast<int>(to - from) < minimum_samples) {
      out.dropped_samples += static_cast<int>(to - from);
      dropped.push_back(lines);
      continue;
    }
    MotionLog p = piece(log, from, to);
    p.file = log.file + " (" + lines + ")";
    out.pieces.push_back(std::move(p));
  }
  if (out.pieces.empty()) {
    throw InputError(log.file, "--drop-outliers", fmt::format("{} jump(s)", jumps.size()),
                     fmt::format("cut at its position jumps, the log leaves no piece of at least "
                                 "{} samples (--min-samples)",
                                 minimum_samples));
  }
  std::string note = fmt::format(
      "{} position jump(s) (--drop-outliers): the log is cut before each into {} piece(s) "
      "fitted as separate logs",
      jumps.size(), out.pieces.size());
  if (out.dropped_samples > 0) {
    std::string list;
    for (std::size_t i = 0; i < dropped.size() && i < 10; ++i) list += (i ? ", " : "") + dropped[i];
    if (dropped.size() > 10) list += fmt::format(", and {} more", dropped.size() - 10);
    note += fmt::format("; {} sample(s) in pieces shorter than {} samples dropped ({})",
                        out.dropped_samples, minimum_samples, list);
  }
  // The log's notes once, on its first piece (identify() prefixes each with the piece's name).
  out.pieces.front().notes = log.notes;
  out.pieces.front().notes.push_back(note);
  return out;
}

}  // namespace feedtune
