// The robot report's number formatting for tables and prose (internal to robot/src): rounded
// for reading, "n/a" for a value that is not finite. The CSV and JSON files use the library's
// shortest round-trip ilc::format_value instead.
#pragma once

#include <cmath>
#include <iomanip>
#include <sstream>
#include <string>

namespace ilc::robot::text {

/// v with `digits` significant digits (iostream default notation).
inline std::string significant(double v, int digits) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream s;
  s << std::setprecision(digits) << v;
  return s.str();
}

/// v with `decimals` digits after the point.
inline std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream s;
  s << std::fixed << std::setprecision(decimals) << v;
  return s.str();
}

}  // namespace ilc::robot::text
