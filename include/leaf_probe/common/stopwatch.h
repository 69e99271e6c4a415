// Elapsed time on the steady clock, for the timings the core reports (stage times, per-query milliseconds).
#pragma once

#include <chrono>

namespace leaf_probe {

using SteadyClock = std::chrono::steady_clock;

inline double msSince(SteadyClock::time_point start) {
  return std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
}

inline double secondsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

}  // namespace leaf_probe
