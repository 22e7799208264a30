#include "plant/feed_drive.h"

#include <fmt/format.h>

#include <algorithm>

namespace feedtune {

FeedDrive paper000_feed_drive() {
  FeedDrive drive;
  drive.axes = {AxisParameters{88.08, 467.20, 45.50}, AxisParameters{97.90, 631.00, 54.80}};
  drive.motors = {MotorConstants{124.76, 10.0}, MotorConstants{200.22, 15.0}};
  return drive;
}

std::string validate(const FeedDrive& drive) {
  if (drive.axes.empty()) return "a feed drive needs at least one axis";
  if (drive.motors.size() != drive.axes.size()) {
    return fmt::format("{} motors for {} axes: one motor per axis", drive.motors.size(),
                       drive.axes.size());
  }
  for (std::size_t i = 0; i < drive.axes.size(); ++i) {
    const AxisParameters& a = drive.axes[i];
    if (!(a.mass > 0.0) || !std::isfinite(a.mass)) return fmt::format("axis {}: mass {} must be > 0", i, a.mass);
    if (!(a.viscous >= 0.0) || !std::isfinite(a.viscous)) return fmt::format("axis {}: viscous {} must be >= 0", i, a.viscous);
    if (!(a.coulomb >= 0.0) || !std::isfinite(a.coulomb)) return fmt::format("axis {}: coulomb {} must be >= 0", i, a.coulomb);
    const MotorConstants& m = drive.motors[i];
    if (!(m.force_constant > 0.0)) return fmt::format("axis {}: force_constant {} must be > 0", i, m.force_constant);
    if (!(m.resistance >= 0.0)) return fmt::format("axis {}: resistance {} must be >= 0", i, m.resistance);
  }
  if (drive.friction.shape == FrictionShape::kSmooth && !(drive.friction.velocity_scale > 0.0)) {
    return fmt::format("friction velocity_scale {} must be > 0", drive.friction.velocity_scale);
  }
  return {};
}

FeedDrive apply_mismatch(const FeedDrive& nominal, const ParameterMismatch& mismatch,
                         const std::vector<int>& axes) {
  FeedDrive truth = nominal;
  for (int i = 0; i < truth.axis_count(); ++i) {
    if (!axes.empty() && std::find(axes.begin(), axes.end(), i) == axes.end()) continue;
    AxisParameters& a = truth.axes[static_cast<std::size_t>(i)];
    a.mass *= 1.0 + mismatch.mass;
    a.viscous *= 1.0 + mismatch.viscous;
    a.coulomb *= 1.0 + mismatch.coulomb;
  }
  return truth;
}

}  // namespace feedtune
