#pragma once
// GainVector: a controller's gains as one named, bounded vector (style point 5).
//
// JSON sees names, NLopt sees a double array in [0, 1]^n (normalised with each gain's
// linear or log scale); the mapping is written once, here.

#include <string>
#include <string_view>
#include <vector>

namespace feedtune {

enum class GainScale { kLinear, kLog };

/// Declaration of one gain: its name, default, admissible range, search scale and unit.
struct GainSpec {
  std::string name;
  double default_value = 0.0;
  double lower = 0.0;   ///< inclusive
  double upper = 0.0;   ///< inclusive
  GainScale scale = GainScale::kLinear;
  std::string unit;     ///< for example "N/m"
  std::string doc;      ///< one line: what the gain does
};

class GainVector {
 public:
  /// All gains at their defaults. Throws std::invalid_argument if a spec is inconsistent
  /// (lower > upper, default outside bounds, log scale with lower <= 0, duplicate name).
  explicit GainVector(std::vector<GainSpec> specs);

  int size() const { return static_cast<int>(specs_.size()); }
  const std::vector<GainSpec>& specs() const { return specs_; }
  const std::vector<double>& values() const { return values_; }
  double value(int i) const { return values_[static_cast<std::size_t>(i)]; }
  /// Index of the named gain, or -1.
  int index(std::string_view name) const;
  /// Value of the named gain; throws std::out_of_range for an unknown name.
  double operator[](std::string_view name) const;
  /// Sets the named gain. Throws std::invalid_argument naming the gain, the value and the
  /// bounds if it is unknown, not finite or out of bounds.
  void set(std::string_view name, double value);

  /// Maps gain i to [0, 1] with its scale (log gains: log(value) linear in [log lo, log hi]).
  double normalized(int i) const;
  /// Sets gain i from a normalised coordinate in [0, 1] (clamped).
  void set_normalized(int i, double unit_value);

 private:
  std::vector<GainSpec> specs_;
  std::vector<double> values_;
};

}  // namespace feedtune
