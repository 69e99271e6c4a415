// Numbers in messages and reports: one copy of the formatting the areas share.
#pragma once

#include <string>

namespace leaf_probe {

/// `v` with `precision` digits after the point (iostream fixed: "nan", "inf" for non-finite values).
std::string formatFixed(double v, int precision = 3);

/// formatFixed, or "-" when `v` is not finite (tables and reports).
std::string formatFixedOrDash(double v, int precision);

/// `v` as iostream writes it by default (6 significant digits, e.g. 0.002, 1e-05).
std::string formatShort(double v);

}  // namespace leaf_probe
