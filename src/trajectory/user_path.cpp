#include "trajectory/user_path.h"

#include "core/input_error.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>

namespace feedtune {

namespace {

using Eigen::Vector2d;

// Interpolation: one cubic spline per axis through (t_k, x_k) and (t_k, y_k), with
// "not-a-knot" end conditions (the third derivative is continuous at the second and the
// second-to-last knot, so the first two and last two intervals are each one cubic).
//
// Why not-a-knot rather than natural: a natural spline forces zero acceleration at both
// ends, which is wrong for almost every sampled path (a sampled circle has centripetal
// acceleration everywhere), and the error it injects near the ends is O(h^2) in position
// and O(1) in acceleration. Not-a-knot assumes nothing about the ends, keeps the O(h^4)
// accuracy of the interior up to the ends and reproduces any cubic polynomial exactly.
// It needs at least 4 points, which is the minimum the loader accepts anyway.
// Clamped (given end slopes) would need data the CSV does not have; periodic would only
// suit closed paths.
//
// The spline is computed in the slope form (as de Boor and MATLAB's spline do): the knot
// slopes s_k solve a tridiagonal system. Thomas' algorithm solves it without pivoting: the
// interior rows are diagonally dominant and, for any positive spacings, eliminating the
// not-a-knot end rows leaves every pivot positive.

/// Piecewise-cubic coefficients of one axis on one interval, in the local time w = t - t_k:
///   q(w) = c0 + c1 w + c2 w^2 + c3 w^3.
struct CubicPiece {
  double c0 = 0.0;
  double c1 = 0.0;
  double c2 = 0.0;
  double c3 = 0.0;
};

/// Slopes at the knots of the not-a-knot cubic spline through (t_k, y_k); n >= 4.
std::vector<double> not_a_knot_slopes(const std::vector<double>& t, const std::vector<double>& y) {
  const std::size_t n = t.size();
  std::vector<double> h(n - 1), secant(n - 1);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    h[k] = t[k + 1] - t[k];
    secant[k] = (y[k + 1] - y[k]) / h[k];
  }

  // Row k: sub[k] s_{k-1} + diag[k] s_k + super[k] s_{k+1} = rhs[k].
  std::vector<double> sub(n, 0.0), diag(n, 0.0), super(n, 0.0), rhs(n, 0.0);
  const double span_first = t[2] - t[0];
  diag[0] = h[1];
  super[0] = span_first;
  rhs[0] = ((h[0] + 2.0 * span_first) * h[1] * secant[0] + h[0] * h[0] * secant[1]) / span_first;
  for (std::size_t k = 1; k + 1 < n; ++k) {
    sub[k] = h[k];
    diag[k] = 2.0 * (h[k - 1] + h[k]);
    super[k] = h[k - 1];
    rhs[k] = 3.0 * (h[k] * secant[k - 1] + h[k - 1] * secant[k]);
  }
  const double span_last = t[n - 1] - t[n - 3];
  sub[n - 1] = span_last;
  diag[n - 1] = h[n - 3];
  rhs[n - 1] = (h[n - 2] * h[n - 2] * secant[n - 3] +
                (2.0 * span_last + h[n - 2]) * h[n - 3] * secant[n - 2]) /
               span_last;

  // Thomas' algorithm: forward elimination, then back substitution.
  for (std::size_t k = 1; k < n; ++k) {
    const double factor = sub[k] / diag[k - 1];
    diag[k] -= factor * super[k - 1];
    rhs[k] -= factor * rhs[k - 1];
  }
  std::vector<double> slope(n);
  slope[n - 1] = rhs[n - 1] / diag[n - 1];
  for (std::size_t k = n - 1; k-- > 0;) {
    slope[k] = (rhs[k] - super[k] * slope[k + 1]) / diag[k];
  }
  return slope;
}

/// Cubic Hermite pieces from the knot values and slopes.
std::vector<CubicPiece> cubic_pieces(const std::vector<double>& t, const std::vector<double>& y) {
  const std::vector<double> slope = not_a_knot_slopes(t, y);
  std::vector<CubicPiece> pieces(t.size() - 1);
  for (std::size_t k = 0; k + 1 < t.size(); ++k) {
    const double h = t[k + 1] - t[k];
    const double secant = (y[k + 1] - y[k]) / h;
    pieces[k].c0 = y[k];
    pieces[k].c1 = slope[k];
    pieces[k].c2 = (3.0 * secant - 2.0 * slope[k] - slope[k + 1]) / h;
    pieces[k].c3 = (slope[k] + slope[k + 1] - 2.0 * secant) / (h * h);
  }
  return pieces;
}

class UserPath final : public Trajectory {
 public:
  /// knots start at 0 and increase strictly; at least 4 of them (checked by the factory).
  UserPath(std::vector<double> knots, const std::vector<double>& x, const std::vector<double>& y)
      : knots_(std::move(knots)), x_(cubic_pieces(knots_, x)), y_(cubic_pieces(knots_, y)) {}

  std::string_view name() const override { return "user_path"; }
  double duration() const override { return knots_.back(); }

  PathSample evaluate(double t) const override {
    const double clamped = std::clamp(t, 0.0, knots_.back());
    // Interval k holds [t_k, t_{k+1}); the end time belongs to the last interval.
    const auto after = std::upper_bound(knots_.begin() + 1, knots_.end() - 1, clamped);
    const auto k = static_cast<std::size_t>(after - knots_.begin()) - 1;
    const double w = clamped - knots_[k];

    PathSample sample;
    sample.position = Vector2d(value(x_[k], w), value(y_[k], w));
    sample.velocity = Vector2d(first(x_[k], w), first(y_[k], w));
    sample.acceleration = Vector2d(second(x_[k], w), second(y_[k], w));
    sample.jerk = Vector2d(6.0 * x_[k].c3, 6.0 * y_[k].c3);
    return sample;
  }

 private:
  static double value(const CubicPiece& c, double w) {
    return c.c0 + w * (c.c1 + w * (c.c2 + w * c.c3));
  }
  static double first(const CubicPiece& c, double w) {
    return c.c1 + w * (2.0 * c.c2 + w * 3.0 * c.c3);
  }
  static double second(const CubicPiece& c, double w) { return 2.0 * c.c2 + w * 6.0 * c.c3; }

  std::vector<double> knots_;
  std::vector<CubicPiece> x_;
  std::vector<CubicPiece> y_;
};

constexpr std::size_t kMinimumPoints = 4;

std::string format_number(double value) {
  std::array<char, 32> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

// ---------------------------------------------------------------------------------------
// CSV reading. Plain comma-separated text: no quoting, no escapes. Blank lines and lines whose
// first non-blank character is '#' are skipped anywhere; the first other line is the header.

std::string_view trim(std::string_view text) {
  const auto is_blank = [](char ch) { return std::isspace(static_cast<unsigned char>(ch)) != 0; };
  while (!text.empty() && is_blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_blank(text.back())) text.remove_suffix(1);
  return text;
}

bool is_skipped_line(std::string_view line) {
  const std::string_view content = trim(line);
  return content.empty() || content.front() == '#';
}

/// The trimmed field number `index` (0-based) of a comma-separated line, or false when the
/// line has fewer fields. Visits the line once per call; rows are short.
bool field_at(std::string_view line, std::size_t index, std::string_view& field) {
  std::size_t start = 0;
  for (std::size_t i = 0; i < index; ++i) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) return false;
    start = comma + 1;
  }
  const std::size_t end = line.find(',', start);
  field = trim(
      line.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start));
  return true;
}

std::size_t field_count(std::string_view line) {
  return static_cast<std::size_t>(std::count(line.begin(), line.end(), ',')) + 1;
}

std::string lowercase(std::string_view text) {
  std::string out(text);
  for (char& ch : out) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return out;
}

enum class NumberStatus { kParsed, kMalformed, kOutOfRange };

/// Parses a whole field as a decimal or scientific number (locale independent). std::from_chars
/// rejects a leading '+', which spreadsheets sometimes write, so one is skipped here. "nan" and
/// "inf" parse; the caller rejects them as not finite.
NumberStatus parse_number(std::string_view text, double& value) {
  if (text.size() > 1 && text.front() == '+' && text[1] != '-' && text[1] != '+') {
    text.remove_prefix(1);
  }
  if (text.empty()) return NumberStatus::kMalformed;
  const char* const end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, value);
  if (result.ptr != end) return NumberStatus::kMalformed;
  if (result.ec == std::errc::result_out_of_range) return NumberStatus::kOutOfRange;
  return result.ec == std::errc() ? NumberStatus::kParsed : NumberStatus::kMalformed;
}

std::string line_field(std::size_t line, std::string_view column) {
  std::string field = "line " + std::to_string(line);
  if (!column.empty()) field += ", column " + std::string(column);
  return field;
}

}  // namespace

TrajectoryPtr make_user_path(const std::vector<double>& t, const std::vector<Eigen::Vector2d>& p,
                             const std::string& source) {
  if (t.size() != p.size()) {
    throw std::invalid_argument("make_user_path: " + std::to_string(t.size()) + " times but " +
                                std::to_string(p.size()) + " points");
  }
  if (t.size() < kMinimumPoints) {
    throw InputError(source, "", std::to_string(t.size()) + " points",
                     "a user path needs at least 4 points (t, x, y)");
  }
  const auto point_field = [](std::size_t k, const char* column) {
    return "point " + std::to_string(k + 1) + ", " + column;
  };
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (!std::isfinite(t[k])) {
      throw InputError(source, point_field(k, "t"), format_number(t[k]), "must be finite");
    }
    if (!std::isfinite(p[k].x())) {
      throw InputError(source, point_field(k, "x"), format_number(p[k].x()), "must be finite");
    }
    if (!std::isfinite(p[k].y())) {
      throw InputError(source, point_field(k, "y"), format_number(p[k].y()), "must be finite");
    }
    if (k > 0 && !(t[k] > t[k - 1])) {
      throw InputError(
          source, point_field(k, "t"), format_number(t[k]),
          "times must increase strictly (previous point has t = " + format_number(t[k - 1]) + ")");
    }
  }

  std::vector<double> knots(t.size()), x(t.size()), y(t.size());
  for (std::size_t k = 0; k < t.size(); ++k) {
    knots[k] = t[k] - t[0];
    x[k] = p[k].x();
    y[k] = p[k].y();
  }
  return std::make_shared<const UserPath>(std::move(knots), x, y);
}

TrajectoryPtr load_user_path(const std::string& csv_file) {
  std::ifstream in(csv_file);
  if (!in) throw InputError(csv_file, "", "", "cannot open the file for reading");

  std::string line;
  std::size_t line_number = 0;
  const auto next_line = [&]() {
    while (std::getline(in, line)) {
      ++line_number;
      if (!line.empty() && line.back() == '\r') line.pop_back();  // CRLF files
      if (!is_skipped_line(line)) return true;
    }
    return false;
  };

  if (!next_line()) {
    throw InputError(csv_file, "", "",
                     "no header row: the file has no lines other than blanks and comments");
  }

  // Column index of t, x and y in the header.
  constexpr std::array<const char*, 3> kColumns = {"t", "x", "y"};
  std::array<std::size_t, 3> column_index{};
  std::array<bool, 3> column_found{};
  const std::size_t header_line = line_number;
  const std::size_t header_fields = field_count(line);
  for (std::size_t i = 0; i < header_fields; ++i) {
    std::string_view name;
    field_at(line, i, name);
    const std::string key = lowercase(name);
    for (std::size_t c = 0; c < kColumns.size(); ++c) {
      if (key != kColumns[c]) continue;
      if (column_found[c]) {
        throw InputError(
            csv_file, line_field(header_line, ""), std::string(name),
            "column " + std::string(kColumns[c]) + " appears more than once in the header");
      }
      column_found[c] = true;
      column_index[c] = i;
    }
  }
  for (std::size_t c = 0; c < kColumns.size(); ++c) {
    if (!column_found[c]) {
      throw InputError(csv_file, line_field(header_line, ""), line,
                       "the header must name columns t, x and y; column " +
                           std::string(kColumns[c]) + " is missing");
    }
  }

  std::vector<double> times;
  std::vector<Eigen::Vector2d> points;
  std::size_t previous_line = 0;
  while (next_line()) {
    std::array<double, 3> values{};
    for (std::size_t c = 0; c < kColumns.size(); ++c) {
      std::string_view text;
      if (!field_at(line, column_index[c], text)) {
        throw InputError(csv_file, line_field(line_number, kColumns[c]), line,
                         "short row: " + std::to_string(field_count(line)) +
                             " fields, but column " + kColumns[c] + " is field " +
                             std::to_string(column_index[c] + 1));
      }
      const NumberStatus status = parse_number(text, values[c]);
      if (status != NumberStatus::kParsed) {
        throw InputError(csv_file, line_field(line_number, kColumns[c]),
                         "'" + std::string(text) + "'",
                         status == NumberStatus::kOutOfRange ? "number out of the range of double"
                                                             : "not a number");
      }
      if (!std::isfinite(values[c])) {
        throw InputError(csv_file, line_field(line_number, kColumns[c]), std::string(text),
                         "must be finite");
      }
    }
    if (!times.empty() && !(values[0] > times.back())) {
      throw InputError(csv_file, line_field(line_number, "t"), format_number(values[0]),
                       "time must increase strictly (line " + std::to_string(previous_line) +
                           " has t = " + format_number(times.back()) + ")");
    }
    times.push_back(values[0]);
    points.emplace_back(values[1], values[2]);
    previous_line = line_number;
  }
  if (in.bad()) throw InputError(csv_file, "", "", "read error");

  if (times.size() < kMinimumPoints) {
    throw InputError(csv_file, "", std::to_string(times.size()) + " data rows",
                     "a user path needs at least 4 data rows");
  }
  return make_user_path(times, points, csv_file);
}

}  // namespace feedtune
