#include "pipeline/robot/rg2_geometry.h"

#include <algorithm>
#include <cmath>

#include "pipeline/core/check.h"

namespace pb {
namespace {
// Opening at theta = 0 (links parallel to z).
constexpr double kMidOpening = 2 * (kRg2PivotY - kRg2PadInset);
}  // namespace

double Rg2OpeningFromAngle(double hinge_rad) {
  PB_CHECK(std::isfinite(hinge_rad), "hinge_rad = " << hinge_rad);
  return kMidOpening + 2 * kRg2LinkLength * std::sin(hinge_rad);
}

double Rg2AngleFromOpening(double opening_m) {
  PB_CHECK(opening_m >= -1e-6 && opening_m <= kRg2MaxOpening + 1e-6,
           "opening_m = " << opening_m << " outside [0, " << kRg2MaxOpening << "]");
  const double s = (opening_m - kMidOpening) / (2 * kRg2LinkLength);
  return std::asin(std::clamp(s, -1.0, 1.0));
}

double Rg2TcpDepth(double opening_m) {
  return kRg2PivotDepth + kRg2LinkLength * std::cos(Rg2AngleFromOpening(opening_m)) +
         kRg2PadBelowLinkEnd;
}

}  // namespace pb
