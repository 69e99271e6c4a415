// The JSON files the project writes (summary.json, accuracy.json, calibration reports, cloud sidecars, tool and
// bench output) are built as nlohmann::json values and written by jsonText (docs/architecture.md, common).
#pragma once

#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "leaf_probe/common/result.h"

namespace leaf_probe {

/// A JSON value whose objects keep their members in insertion order (the order the files have always had).
using Json = nlohmann::ordered_json;

/// `value` as JSON text on one line, members as `"key": value` separated by `", "`. Non-finite numbers (NaN, +-Inf)
/// are written as null, never as bare `nan`/`inf`; other doubles with 15 significant digits (integral ones without a
/// fraction, e.g. 30); strings escaped by nlohmann (invalid UTF-8 replaced, never thrown).
std::string jsonText(const Json& value);

/// jsonText(value) and a newline written to `path`.
Status writeJsonFile(const std::string& path, const Json& value);

/// [x, y, z].
Json jsonArray(const Eigen::Vector3d& v);

/// `v`, or null when `v` is not finite (the same as jsonText writes; for values kept as Json and compared).
Json jsonNumber(double v);

}  // namespace leaf_probe
