#pragma once
// A recorded motion log as identification reads it: time stamps and, per axis, position and
// applied force in SI units. Where the numbers come from (a CSV file, its columns, units and
// dialect) is io/log_csv.h's business, not identification's: this is the domain type both share.

#include <cstddef>
#include <string>
#include <vector>

namespace feedtune {

/// The signals of one axis, converted to SI.
struct AxisRecord {
  std::string axis;
  std::vector<double> position_m;
  std::vector<double> force_n;           ///< applied over [t_k, t_k+1)
  std::vector<double> velocity_m_per_s;  ///< empty unless a velocity column was mapped
  double force_constant_n_per_a = 0.0;   ///< > 0 when the force came from a current
  std::string position_column;           ///< header name of the position column (for errors)
};

struct MotionLog {
  std::string file;
  double sample_time_s = 0.0;  ///< median interval [s]
  std::vector<double> time_s;
  std::vector<std::size_t> lines;  ///< the file's line (1-based) of each sample, for errors
  std::vector<AxisRecord> axes;
  std::vector<std::string> notes;  ///< what was handled rather than rejected
  int samples() const { return static_cast<int>(time_s.size()); }
  double duration_s() const { return time_s.empty() ? 0.0 : time_s.back() - time_s.front(); }
};

}  // namespace feedtune
