#include "io/csv_table.h"

#include "core/input_error.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <system_error>

namespace feedtune {

namespace {

/// Values longer than this are cut in messages.
constexpr std::size_t kQuotedLength = 48;
/// A header's column list is cut after this many characters in messages.
constexpr std::size_t kHeaderListLength = 240;
/// How far into the file encoding problems (NUL bytes) are looked for.
constexpr std::size_t kEncodingWindow = 4096;

constexpr std::array<char, 3> kDelimiters = {',', ';', '\t'};

bool is_blank(char ch) { return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\f' || ch == '\v'; }

/// Trims blanks except the delimiter (a tab may be one).
std::string_view trim(std::string_view text, char delimiter) {
  const auto blank = [delimiter](char ch) { return ch != delimiter && is_blank(ch); };
  while (!text.empty() && blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && blank(text.back())) text.remove_suffix(1);
  return text;
}

/// Blank, or a comment: its first non-blank character is '#'.
bool skipped(std::string_view line) {
  for (const char ch : line) {
    if (!is_blank(ch)) return ch == '#';
  }
  return true;
}

/// A column name in a field ("line 7, column NAME"), cut when long.
std::string column_label(std::string_view name) {
  return name.size() <= kQuotedLength ? std::string(name)
                                      : std::string(name.substr(0, kQuotedLength)) + "...";
}

std::string delimiter_label(char delimiter) {
  return delimiter == '\t' ? std::string("tab") : fmt::format("'{}'", delimiter);
}

enum class NumberStatus { kParsed, kMalformed, kOutOfRange };

/// The whole of `text` as a double (std::from_chars: locale independent); a leading '+', which
/// spreadsheets write, is skipped. "nan" and "inf" parse: the caller refuses them.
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

/// "1,25" (one comma between digits, a number with a point instead): a decimal comma.
bool is_decimal_comma(std::string_view text) {
  const std::size_t comma = text.find(',');
  if (comma == std::string_view::npos || text.find(',', comma + 1) != std::string_view::npos)
    return false;
  std::string pointed(text);
  pointed[comma] = '.';
  double value = 0.0;
  return parse_number(pointed, value) == NumberStatus::kParsed;
}

bool looks_numeric(std::string_view text) {
  double value = 0.0;
  return !text.empty() &&
         (parse_number(text, value) != NumberStatus::kMalformed || is_decimal_comma(text));
}

/// How often each candidate delimiter occurs in `line` outside double quotes.
std::array<std::size_t, 3> delimiter_counts(std::string_view line) {
  std::array<std::size_t, 3> counts{};
  bool quoted = false;
  for (const char ch : line) {
    if (ch == '"') quoted = !quoted;
    if (quoted) continue;
    for (std::size_t d = 0; d < kDelimiters.size(); ++d) {
      if (ch == kDelimiters[d]) ++counts[d];
    }
  }
  return counts;
}

/// A line of numbers, whichever of the delimiters separates them (decimal commas included:
/// "0;1,5" is two numbers, not a header naming "0;1" and "5").
bool numbers_only(std::string_view line) {
  if (line.find('"') != std::string_view::npos) return false;
  for (const char d : kDelimiters) {
    bool all = true;
    std::size_t start = 0;
    while (all) {
      const std::size_t at = line.find(d, start);
      all = looks_numeric(
          trim(line.substr(start, at == std::string_view::npos ? at : at - start), d));
      if (at == std::string_view::npos) break;
      start = at + 1;
    }
    if (all) return true;
  }
  return false;
}

}  // namespace

std::optional<char> delimiter_from_name(std::string_view name) {
  if (name == "auto") return '\0';
  if (name == "," || name == ";" || name == "\t") return name.front();
  if (name == "tab") return '\t';
  return std::nullopt;
}

std::string quote_for_message(std::string_view value, std::size_t limit) {
  const std::size_t shown = std::min(value.size(), limit);
  std::string out = "'";
  for (std::size_t i = 0; i < shown; ++i) {
    const auto byte = static_cast<unsigned char>(value[i]);
    if (byte < 0x20 || byte == 0x7f) {
      out += fmt::format("\\x{:02x}", static_cast<unsigned>(byte));
    } else {
      out += value[i];
    }
  }
  out += shown < value.size() ? fmt::format("...' ({} characters)", value.size()) : "'";
  return out;
}

CsvReader::CsvReader(std::string_view text, std::string file, const CsvDialect& dialect)
    : text_(text), file_(std::move(file)), delimiter_setting_(dialect.delimiter_setting) {
  if (text_.empty()) fail("", "", "empty file: no header row and no data");
  check_encoding();
  if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;  // UTF-8 byte-order mark

  std::string_view line;
  if (!next_line(line)) {
    fail("", "", "no header row: the file has no lines other than blanks and comments");
  }
  CsvDialect chosen = dialect;
  // Excel's first line "sep=;" names the delimiter; the header follows it.
  const std::string_view content = trim(line, '\0');
  if (content.size() == 5 && content.substr(0, 4) == "sep=" &&
      std::find(kDelimiters.begin(), kDelimiters.end(), content[4]) != kDelimiters.end()) {
    if (chosen.delimiter == 0) chosen.delimiter = content[4];
    line_ = line_number_;
    if (!next_line(line)) {
      fail(location(), "", "no header row after the 'sep=' line");
    }
  }
  header_line_ = line_number_;
  line_ = line_number_;
  if (numbers_only(line)) {
    fail(location(), quote_for_message(line),
         "no header line: the first line holds numbers; add a header naming the columns");
  }
  detect_delimiter(line, chosen);
  read_header(line);
}

void CsvReader::fail(std::string field, std::string value, std::string rule) const {
  throw InputError(file_, std::move(field), std::move(value), std::move(rule));
}

std::string CsvReader::location(std::optional<std::size_t> column) const {
  std::string s = "line " + std::to_string(line_);
  if (column) {
    s += ", column " +
         (*column < header_.size() ? column_label(header_[*column]) : std::to_string(*column + 1));
  }
  return s;
}

void CsvReader::check_encoding() const {
  const std::string_view head = text_.substr(0, kEncodingWindow);
  const auto starts = [&](std::string_view magic) { return head.substr(0, magic.size()) == magic; };
  using namespace std::string_view_literals;
  if (starts("\xFF\xFE\0\0"sv) || starts("\0\0\xFE\xFF"sv)) {
    fail("", "",
         "UTF-32 text: feedtune reads UTF-8 (or ASCII) CSV; convert it, for example "
         "`iconv -f UTF-32 -t UTF-8 IN.csv > OUT.csv`");
  }
  const std::size_t nul = head.find('\0');
  // Text in UTF-16 without a byte-order mark: an ASCII character is one NUL and one other byte.
  const bool wide = head.size() >= 2 && ((head[0] == '\0') != (head[1] == '\0'));
  if (starts("\xFF\xFE"sv) || starts("\xFE\xFF"sv) || wide) {
    fail("", "",
         "UTF-16 text (a NUL byte between characters): feedtune reads UTF-8 (or ASCII) "
         "CSV; convert it, for example `iconv -f UTF-16 -t UTF-8 IN.csv > OUT.csv`");
  }
  if (starts("\x1F\x8B"sv)) {
    fail("", "", "a gzip-compressed file: decompress it first (`gunzip -k`, or read `<(zcat F)`)");
  }
  if (starts("PK\x03\x04"sv)) {
    fail("", "", "a ZIP archive (an .xlsx workbook?), not a CSV text: export the sheet as CSV");
  }
  if (nul != std::string_view::npos) {
    fail(fmt::format("byte {}", nul + 1), "", "binary data (a NUL byte), not a CSV text");
  }
  // Classic Mac line ends: CR alone. The first line then holds the whole file.
  const std::size_t newline = head.find('\n');
  const std::size_t cr = head.find('\r');
  if (cr != std::string_view::npos && cr + 1 < head.size() && head[cr + 1] != '\n' &&
      (newline == std::string_view::npos || cr < newline)) {
    fail("", "",
         "bare CR line ends (classic Mac): convert them to LF or CRLF, for example "
         "`tr '\\r' '\\n' < IN.csv > OUT.csv`");
  }
}

bool CsvReader::next_line(std::string_view& line) {
  while (pos_ < text_.size()) {
    const std::size_t end = text_.find('\n', pos_);
    line = text_.substr(pos_, end == std::string_view::npos ? std::string_view::npos : end - pos_);
    pos_ = end == std::string_view::npos ? text_.size() : end + 1;
    ++line_number_;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!skipped(line)) return true;
  }
  return false;
}

void CsvReader::detect_delimiter(std::string_view header, const CsvDialect& dialect) {
  const std::array<std::size_t, 3> counts = delimiter_counts(header);
  const auto present = [&](char d) {
    return counts[static_cast<std::size_t>(std::find(kDelimiters.begin(), kDelimiters.end(), d) -
                                           kDelimiters.begin())];
  };
  if (dialect.delimiter != 0) {
    if (std::find(kDelimiters.begin(), kDelimiters.end(), dialect.delimiter) == kDelimiters.end())
      fail("", delimiter_label(dialect.delimiter), "the delimiter must be ',', ';' or tab");
    delimiter_ = dialect.delimiter;
    if (present(delimiter_) == 0) {
      for (const char other : kDelimiters) {
        if (present(other) > 0) {
          fail(location(), quote_for_message(header),
               fmt::format("the header has no {} (the delimiter {} gives) but {} {}: set {} to "
                           "that delimiter, or to auto",
                           delimiter_label(delimiter_), delimiter_setting_, present(other),
                           delimiter_label(other), delimiter_setting_));
        }
      }
    }
    return;
  }
  std::size_t best = 0;
  for (std::size_t d = 1; d < kDelimiters.size(); ++d) {
    if (counts[d] > counts[best]) best = d;
  }
  if (counts[best] == 0) {
    // One column, or columns separated by blanks (space-separated, fixed width).
    const std::string_view content = trim(header, '\0');
    if (std::any_of(content.begin(), content.end(), [](char ch) { return ch == ' '; })) {
      fail(location(), quote_for_message(header),
           "space-separated or fixed-width columns: the header has no ',', ';' or tab between "
           "its names; feedtune reads delimited CSV: convert it, for example `tr -s ' ' ',' < "
           "IN.txt > OUT.csv`");
    }
    delimiter_ = ',';
    return;
  }
  for (std::size_t d = 0; d < kDelimiters.size(); ++d) {
    if (d != best && counts[d] == counts[best]) {
      fail(location(), quote_for_message(header),
           fmt::format("ambiguous delimiter: the header has {0} {1} and {0} {2}; set {3}",
                       counts[best], delimiter_label(kDelimiters[std::min(d, best)]),
                       delimiter_label(kDelimiters[std::max(d, best)]), delimiter_setting_));
    }
  }
  delimiter_ = kDelimiters[best];
}

void CsvReader::read_header(std::string_view line) {
  split(line);
  if (std::all_of(fields_.begin(), fields_.end(), looks_numeric)) {
    fail(location(), quote_for_message(line),
         "no header line: the first line holds numbers; add a header naming the columns");
  }
  for (std::size_t i = 0; i < fields_.size(); ++i) {
    if (fields_[i].empty()) {
      fail(location(), quote_for_message(line),
           fmt::format("header field {} is empty: every column needs a name", i + 1));
    }
  }
  header_.assign(fields_.begin(), fields_.end());
  // Names given twice, found by sorting (a pairwise check is quadratic in a header of 10^5
  // columns); the first column that repeats an earlier name is the one reported.
  std::vector<std::size_t> order(header_.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return header_[a] < header_[b]; });
  std::optional<std::size_t> repeat;
  for (std::size_t k = 1; k < order.size(); ++k) {
    if (header_[order[k]] == header_[order[k - 1]] &&
        (k < 2 || header_[order[k - 2]] != header_[order[k]]) && (!repeat || order[k] < *repeat)) {
      repeat = order[k];
    }
  }
  if (repeat) {
    const std::string& name = header_[*repeat];
    fail(fmt::format("line {}, column {}", line_, column_label(name)), quote_for_message(name),
         "column named twice in the header");
  }
}

std::optional<std::size_t> CsvReader::find(std::string_view name) const {
  const auto it = std::find(header_.begin(), header_.end(), name);
  if (it == header_.end()) return std::nullopt;
  return static_cast<std::size_t>(it - header_.begin());
}

std::string CsvReader::header_list() const {
  std::string s;
  for (const std::string& name : header_) s += (s.empty() ? "" : ", ") + name;
  return quote_for_message(s, kHeaderListLength);
}

void CsvReader::split(std::string_view line) {
  fields_.clear();
  if (line.find('"') != std::string_view::npos) {
    split_quoted(line);
    return;
  }
  std::size_t start = 0;
  while (true) {
    const std::size_t at = line.find(delimiter_, start);
    if (at == std::string_view::npos) {
      fields_.push_back(trim(line.substr(start), delimiter_));
      return;
    }
    fields_.push_back(trim(line.substr(start, at - start), delimiter_));
    start = at + 1;
  }
}

void CsvReader::split_quoted(std::string_view line) {
  // Unescaped fields never exceed the line: with this capacity the views into unquoted_ stay
  // valid while it grows.
  unquoted_.clear();
  unquoted_.reserve(line.size());
  const std::size_t n = line.size();
  std::size_t i = 0;
  while (true) {
    std::size_t j = i;
    while (j < n && line[j] != delimiter_ && is_blank(line[j])) ++j;
    if (j < n && line[j] == '"') {
      const std::size_t begin = unquoted_.size();
      std::size_t k = j + 1;
      while (true) {
        if (k >= n) {
          fail(location(fields_.size()), quote_for_message(line.substr(j)),
               "unclosed quote: a quoted field must end on its line (\"\" inside quotes is one "
               "quote; line breaks inside quotes are not read)");
        }
        if (line[k] == '"') {
          if (k + 1 < n && line[k + 1] == '"') {
            unquoted_ += '"';
            k += 2;
            continue;
          }
          ++k;
          break;
        }
        unquoted_ += line[k++];
      }
      while (k < n && line[k] != delimiter_ && is_blank(line[k])) ++k;
      if (k < n && line[k] != delimiter_) {
        fail(location(fields_.size()), quote_for_message(line.substr(j, k + 1 - j)),
             "text after the closing quote of a field (a quote inside a quoted field is "
             "written \"\")");
      }
      fields_.emplace_back(unquoted_.data() + begin, unquoted_.size() - begin);
      if (k >= n) return;
      i = k + 1;
    } else {
      const std::size_t at = line.find(delimiter_, i);
      fields_.push_back(
          trim(line.substr(i, at == std::string_view::npos ? at : at - i), delimiter_));
      if (at == std::string_view::npos) return;
      i = at + 1;
    }
  }
}

bool CsvReader::next_row() {
  std::string_view line;
  if (!next_line(line)) return false;
  line_ = line_number_;
  split(line);
  if (fields_.size() != header_.size()) {
    std::string rule = fmt::format("every row needs as many fields as the header ({}, line {})",
                                   header_.size(), header_line_);
    if (fields_.size() > header_.size() && delimiter_ == ',') {
      rule +=
          "; if the numbers use a decimal comma ('1,25'), the commas split them: export the "
          "file with a decimal point";
    }
    fail(location(), fmt::format("{} fields", fields_.size()), rule);
  }
  ++rows_;
  return true;
}

double CsvReader::number(std::size_t column) const {
  const std::string_view text = fields_[column];
  if (text.empty()) {
    fail(location(column), "an empty field",
         "missing value: every column read needs a finite number in every row");
  }
  double value = 0.0;
  const NumberStatus status = parse_number(text, value);
  if (status == NumberStatus::kMalformed) {
    if (is_decimal_comma(text)) {
      // A ';' or tab file converts with one substitution; in a ',' file the commas also
      // separate the fields, so only a new export helps.
      fail(location(column), quote_for_message(text),
           delimiter_ == ','
               ? std::string("decimal comma: feedtune reads numbers with a decimal point "
                             "('1.25'); export the file with a decimal point")
               : fmt::format("decimal comma: feedtune reads numbers with a decimal point "
                             "('1.25'); export with a point, or convert the {}-separated file, "
                             "for example `sed 's/,/./g' IN.csv > OUT.csv`",
                             delimiter_label(delimiter_)));
    }
    fail(location(column), quote_for_message(text), "not a number");
  }
  if (status == NumberStatus::kOutOfRange) {
    fail(location(column), quote_for_message(text),
         "number out of range: its magnitude is beyond what a double holds (about 2.2e-308 to "
         "1.8e308)");
  }
  if (!std::isfinite(value)) {
    fail(location(column), quote_for_message(text), "must be finite (no NaN or infinity)");
  }
  return value;
}

void CsvReader::require_rows() const {
  if (rows_ == 0) {
    fail(fmt::format("line {}", header_line_), header_list(),
         "the file holds a header but no data rows");
  }
}

}  // namespace feedtune
