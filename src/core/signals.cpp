#include "core/signals.h"

#include <cmath>

namespace feedtune {

double signed_power(double x, double y) { return std::copysign(std::pow(std::abs(x), y), x); }

}  // namespace feedtune
