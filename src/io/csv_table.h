#pragma once
// The one CSV reader of the toolkit: motion logs (io/log_csv.h) and user paths
// (io/user_path_csv.h) both read their text through CsvReader. Format: README "System
// identification" (Logs) and scenarios/README.md (user paths).
//
// Accepted: a UTF-8 byte-order mark; LF or CRLF line ends; ',', ';' or tab between fields,
// detected from the header line (the delimiter that occurs in it, outside quotes) or given;
// Excel's "sep=;" first line; fields quoted RFC 4180 style ("a ""b""", with the delimiter
// inside; no line break inside quotes); blanks around fields; blank lines and lines whose first
// non-blank character is '#', anywhere. The first other line is the header: one non-empty,
// distinct name per column. Every later line is a row with as many fields as the header.
//
// Refused with an InputError that names the dialect (file, "line L" or "line L, column C", the
// value quoted and capped in length, the rule): an empty file; UTF-16/UTF-32 text, a gzip or ZIP
// (.xlsx) file, other binary data; bare CR line ends; a header line of numbers ("no header
// line"); space-separated or fixed-width columns; a header that mixes ',' and ';' equally; a
// given delimiter absent from a header that holds another; a decimal comma ("1,25"); an
// unclosed quote or text after a closing quote; an empty header name or one given twice; a
// ragged row. Numbers (number()): decimal or scientific, locale independent, a leading '+'
// allowed; empty, not a number, out of the range of double, NaN and infinity are refused.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace feedtune {

/// How a CSV is read.
struct CsvDialect {
  char delimiter = 0;  ///< ',', ';' or '\t'; 0: detected from the header line
  /// The setting that chooses the delimiter, named in the messages that suggest it.
  std::string delimiter_setting = "--delimiter";
};

/// The delimiter a setting names: "auto" (0, detect), ",", ";", "tab" or a tab character;
/// std::nullopt for anything else.
std::optional<char> delimiter_from_name(std::string_view name);

/// The setting values delimiter_from_name accepts, for help texts and messages.
inline constexpr const char* kDelimiterNames = "auto, ',', ';' or tab";

/// `value` in single quotes for an error message, at most a few dozen characters (longer values
/// are cut, with their length), control bytes shown as \xNN: never an unbounded dump.
std::string quote_for_message(std::string_view value, std::size_t limit = 48);

/// Reads a CSV text row by row. The text must outlive the reader; fields are views into it (or
/// into the reader, for quoted fields) valid until the next call of next_row().
class CsvReader {
 public:
  /// Reads up to and including the header. `file` names the text in errors. Throws InputError
  /// (see the file comment) for a refused dialect or header.
  CsvReader(std::string_view text, std::string file, const CsvDialect& dialect = {});

  const std::string& file() const { return file_; }
  char delimiter() const { return delimiter_; }
  std::size_t header_line() const { return header_line_; }  ///< 1-based line of the header
  const std::vector<std::string>& header() const { return header_; }
  std::size_t columns() const { return header_.size(); }
  /// Index of the column named exactly `name`, or std::nullopt.
  std::optional<std::size_t> find(std::string_view name) const;
  /// The header's names, comma-separated and capped, for messages.
  std::string header_list() const;

  /// Moves to the next row; false at the end of the text. Throws InputError for a row whose
  /// field count differs from the header's, or a quoting error.
  bool next_row();
  std::size_t line() const { return line_; }          ///< 1-based line of the current row
  std::size_t rows() const { return rows_; }          ///< rows read so far
  std::string_view field(std::size_t column) const {  ///< trimmed and unquoted
    return fields_[column];
  }
  /// The field of `column` as a finite double. Throws InputError "line L, column NAME" for an
  /// empty field (missing value), text, a decimal comma, a number out of range, NaN, infinity.
  double number(std::size_t column) const;

  /// Throws InputError when no row has been read: a file holding only its header.
  void require_rows() const;

  /// "line L" or "line L, column NAME" (the name capped) for errors about the current row.
  std::string location(std::optional<std::size_t> column = std::nullopt) const;

 private:
  bool next_line(std::string_view& line);
  void split(std::string_view line);
  void split_quoted(std::string_view line);
  void check_encoding() const;
  void detect_delimiter(std::string_view header, const CsvDialect& dialect);
  void read_header(std::string_view line);
  [[noreturn]] void fail(std::string field, std::string value, std::string rule) const;

  std::string_view text_;
  std::string file_;
  std::string delimiter_setting_;
  std::size_t pos_ = 0;
  std::size_t line_number_ = 0;
  char delimiter_ = ',';
  std::size_t header_line_ = 0;
  std::vector<std::string> header_;
  std::size_t line_ = 0;
  std::size_t rows_ = 0;
  std::vector<std::string_view> fields_;
  std::string unquoted_;  ///< the current line's quoted fields, unescaped
};

}  // namespace feedtune
