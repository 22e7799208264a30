#include "io/json_reader.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace feedtune {

std::string describe(const nlohmann::json& value) {
  std::string s = value.dump();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

namespace {
std::string escape_pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}
}  // namespace

JsonReader::JsonReader(const nlohmann::json& value, std::string pointer, std::string file)
    : value_(value), pointer_(std::move(pointer)), file_(std::move(file)) {
  if (!value_.is_object()) {
    throw InputError(file_, pointer_.empty() ? "/" : pointer_, describe(value_), "expected an object");
  }
}

std::string JsonReader::pointer(const std::string& key) const {
  return pointer_ + "/" + escape_pointer_token(key);
}

void JsonReader::fail(const std::string& key, const std::string& rule) const {
  const std::string value = has(key) ? describe(value_.at(key)) : std::string();
  throw InputError(file_, pointer(key), value, rule);
}

bool JsonReader::has(const std::string& key) const { return value_.contains(key); }

const nlohmann::json& JsonReader::get(const std::string& key) {
  used_.insert(key);
  return value_.at(key);
}

double JsonReader::number(const std::string& key, double fallback, NumberRule rule) {
  used_.insert(key);
  if (!has(key)) return fallback;
  return required_number(key, rule);
}

double JsonReader::required_number(const std::string& key, NumberRule rule) {
  used_.insert(key);
  if (!has(key)) fail(key, "required number is missing");
  const nlohmann::json& v = get(key);
  if (!v.is_number()) fail(key, "expected a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(key, "expected a finite number");
  if (rule == NumberRule::kPositive && !(x > 0.0)) fail(key, "must be > 0");
  if (rule == NumberRule::kNonNegative && !(x >= 0.0)) fail(key, "must be >= 0");
  return x;
}

long long JsonReader::integer(const std::string& key, long long fallback, long long minimum) {
  used_.insert(key);
  if (!has(key)) return fallback;
  const nlohmann::json& v = get(key);
  if (!v.is_number_integer()) fail(key, "expected an integer");
  const long long x = v.get<long long>();
  if (x < minimum) fail(key, fmt::format("must be >= {}", minimum));
  return x;
}

bool JsonReader::boolean(const std::string& key, bool fallback) {
  used_.insert(key);
  if (!has(key)) return fallback;
  const nlohmann::json& v = get(key);
  if (!v.is_boolean()) fail(key, "expected true or false");
  return v.get<bool>();
}

std::string JsonReader::string(const std::string& key, const std::string& fallback,
                               const std::vector<std::string>& allowed) {
  used_.insert(key);
  if (!has(key)) return fallback;
  return required_string(key, allowed);
}

std::string JsonReader::required_string(const std::string& key,
                                        const std::vector<std::string>& allowed) {
  if (!has(key)) fail(key, "required string is missing");
  const nlohmann::json& v = get(key);
  if (!v.is_string()) fail(key, "expected a string");
  std::string s = v.get<std::string>();
  if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), s) == allowed.end()) {
    fail(key, fmt::format("expected one of: {}", fmt::join(allowed, ", ")));
  }
  return s;
}

JsonReader JsonReader::object(const std::string& key) {
  used_.insert(key);
  if (!has(key)) fail(key, "required object is missing");
  return JsonReader(get(key), pointer(key), file_);
}

const nlohmann::json& JsonReader::array(const std::string& key) {
  used_.insert(key);
  if (!has(key)) fail(key, "required array is missing");
  const nlohmann::json& v = get(key);
  if (!v.is_array()) fail(key, "expected an array");
  return v;
}

std::vector<double> JsonReader::numbers(const std::string& key) {
  used_.insert(key);
  std::vector<double> out;
  if (!has(key)) return out;
  const nlohmann::json& v = array(key);
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
      throw InputError(file_, fmt::format("{}/{}", pointer(key), i), describe(v[i]),
                       "expected a finite number");
    }
    out.push_back(v[i].get<double>());
  }
  return out;
}

std::vector<int> JsonReader::integers(const std::string& key, int minimum, int maximum) {
  used_.insert(key);
  std::vector<int> out;
  if (!has(key)) return out;
  const nlohmann::json& v = array(key);
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_number_integer() || v[i].get<long long>() < minimum ||
        v[i].get<long long>() > maximum) {
      throw InputError(file_, fmt::format("{}/{}", pointer(key), i), describe(v[i]),
                       fmt::format("expected an integer in [{}, {}]", minimum, maximum));
    }
    out.push_back(v[i].get<int>());
  }
  return out;
}

void JsonReader::finish() const {
  for (auto it = value_.begin(); it != value_.end(); ++it) {
    if (!used_.count(it.key())) {
      std::vector<std::string> known(used_.begin(), used_.end());
      throw InputError(file_, pointer(it.key()), "", "unknown key (known keys: " +
                                                         fmt::format("{}", fmt::join(known, ", ")) + ")");
    }
  }
}

}  // namespace feedtune
