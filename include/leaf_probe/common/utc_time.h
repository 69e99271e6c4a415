// Clock times as the results folder, the logs and the study write them: ISO 8601 in UTC with milliseconds.
#pragma once

#include <string>

namespace leaf_probe {

/// Now as ISO 8601 UTC with milliseconds ("2024-05-01T08:30:00.123Z").
std::string utcNow();
/// A time in seconds since 1970 (UTC) in the same form.
std::string isoUtc(double unix_s);
/// True for "YYYY-MM-DDTHH:MM:SS[.fraction]Z" with fields in range.
bool isIsoUtc(const std::string& text);

}  // namespace leaf_probe
