#pragma once
// JsonReader: strict reading of one JSON object of an input file.
//
// Every accessor names the field by its JSON pointer in the InputError it throws, and
// finish() rejects keys nobody asked for (typos must not be silently ignored).

#include "core/input_error.h"

#include <nlohmann/json.hpp>

#include <set>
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
  /// An integer >= minimum; `fallback` when absent.
  long long integer(const std::string& key, long long fallback, long long minimum);
  bool boolean(const std::string& key, bool fallback);
  /// A string; if `allowed` is non-empty the value must be one of them.
  std::string string(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& allowed = {});
  std::string required_string(const std::string& key, const std::vector<std::string>& allowed = {});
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
  /// Throws InputError for the first key that was never read.
  void finish() const;
  /// An InputError for a key of this object.
  [[noreturn]] void fail(const std::string& key, const std::string& rule) const;

 private:
  const nlohmann::json& get(const std::string& key);
  const nlohmann::json& value_;
  std::string pointer_;
  std::string file_;
  std::set<std::string> used_;
};

/// Short printable form of a JSON value for error messages.
std::string describe(const nlohmann::json& value);

}  // namespace feedtune
