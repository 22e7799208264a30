#pragma once
// The feed drive's friction (feed_drive.h) on lanes (core/lanes.h): c v + L f(v) with each
// lane's own parameters and friction shape, for the plant's and the controllers' lane kernels.
// Include only from .cpp files (it brings in xsimd).

#include "core/lanes.h"
#include "plant/feed_drive.h"

#include <cstddef>

namespace feedtune {

struct FrictionLanes {
  Lanes viscous, coulomb;  ///< c [N s/m], L [N]
  Lanes velocity_scale;    ///< v_s of the smooth shape [m/s] (1 on sign lanes, unused there)
  Lanes sign_shape;        ///< 1 on lanes whose shape is kSign, else 0
  bool any_sign = false;

  /// Lane l from axis_of(l) (its AxisParameters) and friction_of(l) (its FrictionModel), for
  /// every l < kMaxLanes.
  template <class AxisOf, class FrictionOf>
  static FrictionLanes gather(const AxisOf& axis_of, const FrictionOf& friction_of) {
    FrictionLanes r;
    r.viscous = Lanes::gather([&](std::size_t l) { return axis_of(l).viscous; });
    r.coulomb = Lanes::gather([&](std::size_t l) { return axis_of(l).coulomb; });
    r.velocity_scale = Lanes::gather([&](std::size_t l) {
      const FrictionModel& f = friction_of(l);
      return f.shape == FrictionShape::kSign ? 1.0 : f.velocity_scale;
    });
    r.sign_shape = Lanes::gather([&](std::size_t l) {
      return friction_of(l).shape == FrictionShape::kSign ? 1.0 : 0.0;
    });
    for (std::size_t l = 0; l < kMaxLanes; ++l) {
      r.any_sign = r.any_sign || friction_of(l).shape == FrictionShape::kSign;
    }
    return r;
  }

  /// f(v), friction_shape() lane by lane.
  Lanes shape(const Lanes& velocity) const {
    const Lanes smooth = tanh(velocity / velocity_scale);
    return any_sign ? select_where(sign_shape, sign(velocity), smooth) : smooth;
  }
  /// c v + L f(v), friction_force() lane by lane.
  Lanes force(const Lanes& velocity) const { return viscous * velocity + coulomb * shape(velocity); }
};

}  // namespace feedtune
