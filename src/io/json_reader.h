#pragma once
// JsonReader: strict reading of one JSON object of an input file.
//
// Every accessor names the field by its JSON pointer in the InputError it throws, and
// finish() rejects keys nobody asked for (typos must not be silently ignored).

#include "core/input_error.h"

#include <nlohmann/json.hpp>

#include <limits>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace feedtune {

/// A rule a number must satisfy.
enum class NumberRule { kAny, kPositive, kNonNegative };

class JsonReader {
 public:
  /// Throws InputError if `value` is not an object.
  JsonReader(const nlohmann::json& value, std::string pointer, std::string file);

  bool has(const std::string& key) const;
  /// A finite number; `fallback` when absent.
  double number(const std::string& key, double fallback, NumberRule rule = NumberRule::kAny);
  double required_number(const std::string& key, NumberRule rule = NumberRule::kAny);
  /// An integer in [minimum, maximum]; `fallback` when absent. The default maximum keeps a
  /// value that the caller stores in an `int` from wrapping.
  long long integer(const std::string& key, long long fallback, long long minimum,
                    long long maximum = std::numeric_limits<int>::max());
  bool boolean(const std::string& key, bool fallback);
  /// A string; if `allowed` is non-empty the value must be one of them.
  std::string string(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& allowed = {});
  std::string required_string(const std::string& key, const std::vector<std::string>& allowed = {});
  /// A name that becomes part of a file name (file_name_problem); `fallback` when absent.
  std::string file_name(const std::string& key, const std::string& fallback);
  /// A nested object.
  JsonReader object(const std::string& key);
  /// A required array; returns its elements.
  const nlohmann::json& array(const std::string& key);
  /// A list of finite numbers (absent: empty).
  std::vector<double> numbers(const std::string& key);
  /// A list of integers in [minimum, maximum] (absent: empty).
  std::vector<int> integers(const std::string& key, int minimum, int maximum);

  /// JSON pointer of a key of this object.
  std::string pointer(const std::string& key) const;
  const std::string& pointer() const { return pointer_; }
  const std::string& file() const { return file_; }
  const nlohmann::json& value() const { return value_; }
  /// Throws InputError for the first key that was never read; its message lists every key
  /// this reader was asked about (read or tested with has()).
  void finish() const;
  /// An InputError for a key of this object.
  [[noreturn]] void fail(const std::string& key, const std::string& rule) const;

 private:
  const nlohmann::json& get(const std::string& key);
  const nlohmann::json& value_;
  std::string pointer_;
  std::string file_;
  std::set<std::string> used_;
  mutable std::set<std::string> known_;  ///< keys asked about with has(): the keys the format takes
};

/// Short printable form of a JSON value for error messages: at most about 60 characters,
/// built without serialising the whole value (a value can be megabytes).
std::string describe(const nlohmann::json& value);

/// A name that becomes part of a file name (a scenario's, study's, job's or controller's): one
/// path component, 1 to 100 bytes, no '/', '\\', control character or leading '.'. Empty when
/// it is one, else the rule it breaks.
std::string file_name_problem(const std::string& name);

/// Deepest nesting of arrays and objects an input file may have. Scenario files need fewer
/// than ten levels; the limit keeps every recursive walk of a parsed value (serialising,
/// comparing, error messages) far from the stack's end.
inline constexpr int kMaxJsonDepth = 64;

/// Parses the JSON text of input file `file`. Throws InputError naming the file, the place
/// (line and column for syntax, the JSON pointer for a duplicate key) and the rule for:
/// malformed JSON, a number beyond the range of a double (1e400), nesting deeper than
/// kMaxJsonDepth, and a key given twice in one object (JSON leaves open which one counts).
nlohmann::json parse_json_text(const std::string& text, const std::string& file);

/// Runs `read` (a reader of input file `file`) and turns what the domain's constructors throw
/// on values they cannot take (std::logic_error: invalid_argument, out_of_range, ...; a JSON
/// type error) into an InputError naming the file, so no rule an input breaks escapes without
/// its file. An InputError passes as it is.
template <typename Read>
auto as_input_error(const std::string& file, Read&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const InputError&) {
    throw;
  } catch (const std::logic_error& e) {
    throw InputError(file, "", "", e.what());
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file, "", "", e.what());
  }
}

/// Reads and parses input file `path` (parse_json_text); a missing, unreadable or non-regular
/// file is an InputError too.
nlohmann::json read_json_file(const std::string& path);

}  // namespace feedtune
