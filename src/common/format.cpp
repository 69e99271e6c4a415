#include "leaf_probe/common/format.h"

#include <cmath>
#include <sstream>

namespace leaf_probe {

std::string formatFixed(double v, int precision) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(precision);
  os << v;
  return os.str();
}

std::string formatFixedOrDash(double v, int precision) { return std::isfinite(v) ? formatFixed(v, precision) : "-"; }

std::string formatShort(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace leaf_probe
