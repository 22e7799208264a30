#include "io/user_path_csv.h"

#include "core/input_error.h"
#include "io/text_file.h"
#include "trajectory/user_path.h"

#include <fmt/format.h>

#include <array>
#include <cctype>
#include <optional>
#include <vector>

namespace feedtune {

namespace {

constexpr std::size_t kMinimumRows = 4;

std::string lowercase(std::string_view text) {
  std::string out(text);
  for (char& ch : out) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return out;
}

}  // namespace

TrajectoryPtr parse_user_path(std::string_view text, const std::string& file,
                              const CsvDialect& dialect) {
  CsvReader csv(text, file, dialect);
  constexpr std::array<const char*, 3> kColumns = {"t", "x", "y"};
  std::array<std::optional<std::size_t>, 3> index{};
  const std::string header_field = fmt::format("line {}", csv.header_line());
  for (std::size_t i = 0; i < csv.columns(); ++i) {
    const std::string key = lowercase(csv.header()[i]);
    for (std::size_t c = 0; c < kColumns.size(); ++c) {
      if (key != kColumns[c]) continue;
      if (index[c]) {
        throw InputError(file, header_field, quote_for_message(csv.header()[i]),
                         fmt::format("column {} appears more than once in the header (names "
                                     "are matched ignoring case)",
                                     kColumns[c]));
      }
      index[c] = i;
    }
  }
  for (std::size_t c = 0; c < kColumns.size(); ++c) {
    if (!index[c]) {
      throw InputError(file, header_field, csv.header_list(),
                       fmt::format("the header must name columns t, x and y; column {} is missing",
                                   kColumns[c]));
    }
  }

  std::vector<double> times;
  std::vector<Eigen::Vector2d> points;
  std::size_t previous_line = 0;
  while (csv.next_row()) {
    const double t = csv.number(*index[0]);
    const double x = csv.number(*index[1]);
    const double y = csv.number(*index[2]);
    if (!times.empty() && !(t > times.back())) {
      throw InputError(file, csv.location(*index[0]), fmt::format("{}", t),
                       fmt::format("time must increase strictly (line {} has t = {})",
                                   previous_line, times.back()));
    }
    times.push_back(t);
    points.emplace_back(x, y);
    previous_line = csv.line();
  }
  csv.require_rows();
  if (times.size() < kMinimumRows) {
    throw InputError(file, "", fmt::format("{} data rows", times.size()),
                     "a user path needs at least 4 data rows");
  }
  return make_user_path(times, points, file);
}

TrajectoryPtr load_user_path(const std::string& csv_file, const CsvDialect& dialect) {
  return parse_user_path(read_text_file(csv_file, "the user path"), csv_file, dialect);
}

}  // namespace feedtune
