#include "io/json_reader.h"

#include "io/text_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace feedtune {

namespace {

constexpr std::size_t kDescribeBudget = 60;  // characters of a value quoted in a message

// One token of a JSON pointer (RFC 6901): '~' and '/' escaped.
std::string escape_pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

// Appends a short form of `value` to `out`, stopping once `out` reaches the budget; recursion
// is bounded by the budget (each level adds a character) and by kMaxJsonDepth.
void describe_into(const nlohmann::json& value, std::string& out) {
  if (out.size() >= kDescribeBudget) return;
  if (value.is_string()) {
    const std::string& s = value.get_ref<const std::string&>();
    out += nlohmann::json(s.substr(0, kDescribeBudget))
               .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } else if (value.is_array() || value.is_object()) {
    out += value.is_array() ? '[' : '{';
    bool first = true;
    for (auto it = value.begin(); it != value.end() && out.size() < kDescribeBudget; ++it) {
      if (!first) out += ',';
      first = false;
      if (value.is_object())
        out += nlohmann::json(it.key()).dump(-1, ' ', false,
                                             nlohmann::json::error_handler_t::replace) +
               ':';
      describe_into(*it, out);
    }
    if (out.size() < kDescribeBudget) out += value.is_array() ? ']' : '}';
  } else {
    out += value.dump();
  }
}

}  // namespace

std::string describe(const nlohmann::json& value) {
  std::string s;
  describe_into(value, s);
  if (s.size() > kDescribeBudget) s = s.substr(0, kDescribeBudget - 3) + "...";
  return s;
}

namespace {
constexpr std::size_t kMaxFileNameBytes = 100;
}  // namespace

std::string file_name_problem(const std::string& name) {
  if (name.empty()) return "a name that becomes a file name must not be empty";
  if (name.size() > kMaxFileNameBytes) {
    return fmt::format("a name that becomes a file name has at most {} bytes", kMaxFileNameBytes);
  }
  if (name.front() == '.') return "a name that becomes a file name must not start with '.'";
  for (const char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '/' || c == '\\' || u < 0x20 || u == 0x7f) {
      return "a name that becomes a file name must not contain '/', '\\' or control characters";
    }
  }
  return {};
}

namespace {

// Line and column (1-based, columns in bytes) of byte `offset` of `text`.
std::string line_and_column(const std::string& text, std::size_t offset) {
  offset = std::min(offset, text.size());
  std::size_t line = 1, line_start = 0;
  for (std::size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  return fmt::format("line {}, column {}", line, offset - line_start + 1);
}

// A SAX pass over a file's text before it is parsed into a value: it enforces the nesting
// limit and rejects duplicate keys (nlohmann keeps the last silently), tracking the JSON
// pointer of where it is so an error names the place. Throws InputError.
class InputChecker {
 public:
  using json = nlohmann::json;
  InputChecker(const std::string& text, const std::string& file) : text_(text), file_(file) {}

  bool null() { return scalar(); }
  bool boolean(bool) { return scalar(); }
  bool number_integer(json::number_integer_t) { return scalar(); }
  bool number_unsigned(json::number_unsigned_t) { return scalar(); }
  bool number_float(json::number_float_t, const json::string_t&) { return scalar(); }
  bool string(json::string_t&) { return scalar(); }
  bool binary(json::binary_t&) { return scalar(); }
  bool start_object(std::size_t) { return open(true); }
  bool start_array(std::size_t) { return open(false); }
  bool end_object() { return close(); }
  bool end_array() { return close(); }
  bool key(json::string_t& k) {
    Frame& f = frames_.back();
    if (!f.keys.insert(k).second) {
      f.key = k;
      throw InputError(
          file_, pointer(), json(k).dump(-1, ' ', false, json::error_handler_t::replace),
          "key given twice in one object (JSON leaves open which one counts): keep one");
    }
    f.key = k;
    return true;
  }
  bool parse_error(std::size_t position, const std::string& last_token,
                   const nlohmann::detail::exception& e) {
    std::string rule = e.what();
    // nlohmann's text is "[json.exception.parse_error.N] parse error at line L, column C: RULE";
    // the place is given here in the house format, so keep only the rule.
    if (const std::size_t colon = rule.find(": "); colon != std::string::npos)
      rule = rule.substr(colon + 2);
    // ... and not its echo of the text read ("; last read: '...'"), which is unbounded: the
    // token is quoted, capped, as the value.
    if (const std::size_t echo = rule.find("; last read:"); echo != std::string::npos)
      rule.resize(echo);
    if (e.id == kNumberOverflow)
      rule = "number out of range: a double holds magnitudes up to 1.8e308";
    throw InputError(file_, line_and_column(text_, position > 0 ? position - 1 : 0), last_token,
                     "malformed JSON: " + rule);
  }

 private:
  static constexpr int kNumberOverflow = 406;  // nlohmann's parse_error id for 1e400
  struct Frame {
    bool object = false;
    std::set<std::string> keys;
    std::string key;
    std::size_t index = 0;
  };
  bool scalar() {
    if (!frames_.empty() && !frames_.back().object) ++frames_.back().index;
    return true;
  }
  bool open(bool object) {
    if (static_cast<int>(frames_.size()) >= kMaxJsonDepth) {
      throw InputError(
          file_, pointer(), "",
          fmt::format("nested deeper than {} levels of arrays and objects", kMaxJsonDepth));
    }
    frames_.push_back(Frame{object, {}, {}, 0});
    return true;
  }
  bool close() {
    frames_.pop_back();
    return scalar();
  }
  std::string pointer() const {
    std::string p;
    for (const Frame& f : frames_) {
      p += '/';
      p += f.object ? escape_pointer_token(f.key) : std::to_string(f.index);
    }
    return p.empty() ? "/" : p;
  }
  const std::string& text_;
  const std::string& file_;
  std::vector<Frame> frames_;
};

}  // namespace

nlohmann::json parse_json_text(const std::string& text, const std::string& file) {
  InputChecker checker(text, file);
  nlohmann::json::sax_parse(text, &checker);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Unreachable after the checker's pass over the same text; kept so a library difference
    // between the two passes still ends as an input error, not a crash.
    throw InputError(file, "", "", fmt::format("malformed JSON: {}", e.what()));
  }
}

nlohmann::json read_json_file(const std::string& path) {
  return parse_json_text(read_text_file(path), path);
}


JsonReader::JsonReader(const nlohmann::json& value, std::string pointer, std::string file)
    : value_(value), pointer_(std::move(pointer)), file_(std::move(file)) {
  if (!value_.is_object()) {
    throw InputError(file_, pointer_.empty() ? "/" : pointer_, describe(value_),
                     "expected an object");
  }
}

std::string JsonReader::pointer(const std::string& key) const {
  return pointer_ + "/" + escape_pointer_token(key);
}

void JsonReader::fail(const std::string& key, const std::string& rule) const {
  const std::string value = has(key) ? describe(value_.at(key)) : std::string();
  throw InputError(file_, pointer(key), value, rule);
}

bool JsonReader::has(const std::string& key) const {
  known_.insert(key);
  return value_.contains(key);
}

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

long long JsonReader::integer(const std::string& key, long long fallback, long long minimum,
                              long long maximum) {
  used_.insert(key);
  if (!has(key)) return fallback;
  const nlohmann::json& v = get(key);
  if (!v.is_number_integer()) fail(key, "expected an integer");
  const std::string range = maximum == std::numeric_limits<long long>::max()
                                ? fmt::format("must be >= {}", minimum)
                                : fmt::format("must be an integer in [{}, {}]", minimum, maximum);
  // An unsigned value beyond long long's range would wrap in get<long long>().
  if (v.is_number_unsigned() &&
      v.get<unsigned long long>() > static_cast<unsigned long long>(maximum))
    fail(key, range);
  const long long x = v.get<long long>();
  if (x < minimum || x > maximum) fail(key, range);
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

std::string JsonReader::file_name(const std::string& key, const std::string& fallback) {
  used_.insert(key);
  const std::string name = has(key) ? required_string(key) : fallback;
  if (const std::string problem = file_name_problem(name); !problem.empty()) {
    throw InputError(file_, pointer(key), name,
                     has(key) ? problem : problem + " (the default, from the file name)");
  }
  return name;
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
      std::set<std::string> all = known_;
      all.insert(used_.begin(), used_.end());
      std::vector<std::string> known(all.begin(), all.end());
      throw InputError(
          file_, pointer(it.key()), "",
          "unknown key (known keys: " + fmt::format("{}", fmt::join(known, ", ")) + ")");
    }
  }
}

}  // namespace feedtune
