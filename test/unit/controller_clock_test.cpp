// ControllerClock: stamps follow the least-delayed samples, ignore jitter, follow drift, re-learn on a restart.
#include "leaf_probe/driver/controller_clock.h"

#include <gtest/gtest.h>

#include <random>

namespace leaf_probe {
namespace {

TEST(ControllerClock, StampsCarryTheSmallestTransportDelay) {
  ControllerClock clock;
  std::mt19937 rng(5);
  std::exponential_distribution<double> delay(1000.0);  // mean 1 ms, long tail
  const double base = 1000.0, true_min_delay = 0.0002;
  double worst_error = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const double t = 0.008 * i;
    const double stamp = clock.map(t, base + t + true_min_delay + delay(rng));
    if (i > 200) worst_error = std::max(worst_error, std::abs(stamp - (base + t + true_min_delay)));
  }
  EXPECT_LT(worst_error, 0.0005);  // jitter up to tens of ms does not reach the stamps
}

TEST(ControllerClock, FollowsDriftAndRelearnsAfterARestart) {
  ControllerClock clock(1e-3);
  // The local clock runs 50 ppm faster than the controller's: the offset must creep up with it.
  for (int i = 0; i < 10000; ++i) {
    const double t = 0.008 * i;
    clock.map(t, 500.0 + t * (1.0 + 5e-5));
  }
  EXPECT_NEAR(clock.offset_s(), 500.0 + 80.0 * 5e-5, 1e-4);
  // Restart: controller time starts again at 0, much later locally.
  const double stamp = clock.map(0.1, 900.0);
  EXPECT_DOUBLE_EQ(stamp, 900.0);
}

}  // namespace
}  // namespace leaf_probe

namespace leaf_probe {
namespace {

TEST(ControllerClock, UnderSimulatedTimeFollowsTheLeastDelayedClockMessage) {
  // /clock is the controller's time plus a fixed epoch, delivered late: `now` lags the true time by the delay.
  ControllerClock clock;
  clock.setLocalClockFromController(true);
  std::mt19937 rng(7);
  std::exponential_distribution<double> clock_delay(50.0);  // mean 20 ms, long tail (a loaded machine)
  const double epoch = 1.7e9;
  double worst_error = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const double t = 0.008 * i;
    const double stamp = clock.map(t, epoch + t - clock_delay(rng));
    if (i > 200) worst_error = std::max(worst_error, std::abs(stamp - (epoch + t)));
  }
  EXPECT_LT(worst_error, 0.002);  // the min filter of wall time would sit at the worst delay (~0.1 s) instead
}

}  // namespace
}  // namespace leaf_probe
