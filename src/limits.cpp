#include "ilc/limits.hpp"

#include <cassert>
#include <cmath>

namespace ilc {

void InputLimits::validate() const {
  if (u_max) require_positive(*u_max, "u_max");
  if (du_max) require_positive(*du_max, "du_max");
}

namespace {

/// The value nearest to `value` within du of `applied` as the check |v - applied| <= du reads in
/// double. applied + du may round away from applied (or overflow to inf); the loop then steps
/// toward applied one ulp at a time. Since the rounded difference is monotone in v, at most a
/// few steps are needed and v = applied always satisfies the check.
double limit_change(double applied, double value, double du) {
  double v = value > applied ? applied + du : applied - du;
  while (!(std::abs(v - applied) <= du)) v = std::nextafter(v, applied);
  return v;
}

}  // namespace

ClipReport InputLimits::apply(const Vector& applied, Vector& u) const {
  validate();
  const Eigen::Index n = u.size();
  require_signal(applied, n, "applied input");
  require_signal(u, n, "input u");
  ClipReport report;
  for (Eigen::Index t = 0; t < n; ++t) {
    double v = u[t];
    const double change = std::abs(v - applied[t]);
    report.largest_u = std::max(report.largest_u, std::abs(v));
    report.largest_change = std::max(report.largest_change, change);
    bool moved = false;
    if (du_max && !(change <= *du_max)) {
      v = limit_change(applied[t], v, *du_max);
      ++report.du_clipped;
      moved = true;
    }
    if (u_max && !(std::abs(v) <= *u_max)) {
      v = std::copysign(*u_max, v);
      ++report.u_clipped;
      moved = true;
      if (du_max && !(std::abs(v - applied[t]) <= *du_max)) ++report.du_violated;
    }
    if (moved) {
      if (!report.first_clipped) report.first_clipped = t;
      u[t] = v;
    }
    assert(!u_max || std::abs(u[t]) <= *u_max);
  }
  return report;
}

}  // namespace ilc
