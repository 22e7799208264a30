#include "core/gain_vector.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace feedtune {

GainVector::GainVector(std::vector<GainSpec> specs) : specs_(std::move(specs)) {
  for (std::size_t i = 0; i < specs_.size(); ++i) {
    const GainSpec& s = specs_[i];
    if (!(s.lower <= s.upper) || !(s.default_value >= s.lower && s.default_value <= s.upper)) {
      throw std::invalid_argument(fmt::format("gain '{}': default {} outside [{}, {}]", s.name,
                                              s.default_value, s.lower, s.upper));
    }
    if (s.scale == GainScale::kLog && !(s.lower > 0.0)) {
      throw std::invalid_argument(fmt::format("gain '{}': log scale needs lower > 0", s.name));
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (specs_[j].name == s.name) {
        throw std::invalid_argument(fmt::format("gain '{}' declared twice", s.name));
      }
    }
    values_.push_back(s.default_value);
  }
}

int GainVector::index(std::string_view name) const {
  for (std::size_t i = 0; i < specs_.size(); ++i) {
    if (specs_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

double GainVector::operator[](std::string_view name) const {
  const int i = index(name);
  if (i < 0) throw std::out_of_range(fmt::format("no gain named '{}'", name));
  return values_[static_cast<std::size_t>(i)];
}

void GainVector::set(std::string_view name, double value) {
  const int i = index(name);
  if (i < 0) {
    std::string known;
    for (const GainSpec& s : specs_) known += (known.empty() ? "" : ", ") + s.name;
    throw std::invalid_argument(fmt::format("unknown gain '{}' (known: {})", name, known));
  }
  const GainSpec& s = specs_[static_cast<std::size_t>(i)];
  if (!std::isfinite(value) || value < s.lower || value > s.upper) {
    throw std::invalid_argument(fmt::format("gain '{}' = {} must lie in [{}, {}] {}", s.name,
                                            value, s.lower, s.upper, s.unit));
  }
  values_[static_cast<std::size_t>(i)] = value;
}

double GainVector::normalized(int i) const {
  const GainSpec& s = specs_[static_cast<std::size_t>(i)];
  const double v = values_[static_cast<std::size_t>(i)];
  if (s.upper == s.lower) return 0.0;
  if (s.scale == GainScale::kLog) {
    return (std::log(v) - std::log(s.lower)) / (std::log(s.upper) - std::log(s.lower));
  }
  return (v - s.lower) / (s.upper - s.lower);
}

void GainVector::set_normalized(int i, double unit_value) {
  const GainSpec& s = specs_[static_cast<std::size_t>(i)];
  const double u = std::clamp(unit_value, 0.0, 1.0);
  double v = s.scale == GainScale::kLog
                 ? std::exp(std::log(s.lower) + u * (std::log(s.upper) - std::log(s.lower)))
                 : s.lower + u * (s.upper - s.lower);
  values_[static_cast<std::size_t>(i)] = std::clamp(v, s.lower, s.upper);
}

}  // namespace feedtune
