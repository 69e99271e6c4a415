#include "leaf_probe/common/utc_time.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace leaf_probe {

std::string utcNow() {
  using namespace std::chrono;
  return isoUtc(duration<double>(system_clock::now().time_since_epoch()).count());
}

std::string isoUtc(double unix_s) {
  const double whole = std::floor(unix_s);
  const std::time_t seconds = static_cast<std::time_t>(whole);
  const int ms = std::min(999, static_cast<int>(std::lround((unix_s - whole) * 1000.0)));
  std::tm tm{};
  gmtime_r(&seconds, &tm);
  constexpr size_t kTextSize = 64;  // room for any int the compiler assumes a field may hold
  char text[kTextSize];
  std::snprintf(text, sizeof(text), "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  return text;
}

bool isIsoUtc(const std::string& t) {
  // YYYY-MM-DDTHH:MM:SS[.f+]Z
  constexpr size_t kFixed = sizeof("YYYY-MM-DDTHH:MM:SS") - 1;
  if (t.size() < kFixed + 1 || t.back() != 'Z') return false;
  auto digits = [&](size_t from, size_t count, int lo, int hi) {
    int v = 0;
    for (size_t i = from; i < from + count; ++i) {
      if (t[i] < '0' || t[i] > '9') return false;
      v = v * 10 + (t[i] - '0');
    }
    return v >= lo && v <= hi;
  };
  constexpr int kMaxSecond = 60;  // a leap second
  if (!digits(0, 4, 0, 9999) || t[4] != '-' || !digits(5, 2, 1, 12) || t[7] != '-' || !digits(8, 2, 1, 31) ||
      t[10] != 'T' || !digits(11, 2, 0, 23) || t[13] != ':' || !digits(14, 2, 0, 59) || t[16] != ':' ||
      !digits(17, 2, 0, kMaxSecond)) {
    return false;
  }
  if (t.size() == kFixed + 1) return true;
  if (t[kFixed] != '.' || t.size() < kFixed + 3) return false;
  for (size_t i = kFixed + 1; i + 1 < t.size(); ++i) {
    if (t[i] < '0' || t[i] > '9') return false;
  }
  return true;
}

}  // namespace leaf_probe
