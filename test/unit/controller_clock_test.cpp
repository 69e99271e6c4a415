// ControllerClock: stamps follow the least-delayed samples, ignore jitter, follow drift, re-learn on a restart.
#include "leaf_probe/driver/controller_clock.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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

TEST(ControllerClock, UnderSimulatedTimeStampsStayWithinATickDespiteLateClockAndBackloggedPackets) {
  // /clock is the controller's time plus a fixed epoch, received 0-9 ticks late; now and then a packet is read late.
  // The lag histogram is the one measured from the driver on this machine (mockup job, time scale 4, load ~20).
  ControllerClock clock;
  clock.setLocalClockFromController(true);
  std::mt19937 rng(7);
  std::discrete_distribution<int> clock_lag({689, 5358, 2018, 1353, 898, 672, 526, 445, 361, 289});
  std::bernoulli_distribution backlogged(0.016);
  const double epoch = 1.7e9, tick = 0.008;
  double worst_error = 0.0;
  for (int i = 0; i < 5000; ++i) {
    const double c = tick * i;
    const double late_by = backlogged(rng) ? 2 * tick : 0.0;
    const double now = epoch + c + late_by - tick * clock_lag(rng);
    const double stamp = clock.map(c, now);
    if (c > 2.0) worst_error = std::max(worst_error, std::abs(stamp - (epoch + c)));
  }
  EXPECT_LE(worst_error, tick + 1e-6);  // a tick early (the typical /clock lag); the running maximum sat at the backlog
}

}  // namespace
}  // namespace leaf_probe

namespace leaf_probe {
namespace {

// Simulated time as the fake controller makes it: /clock ticks with the controller (8 ms), so `now` is the epoch
// plus the controller time of the last /clock received (0-2 ticks behind), and a burst of state packets can sit in a
// backlog (a loaded start-up: every node starting at once).
double simulatedNow(double epoch, double tick_s, double controller_s, int clock_lag_ticks) {
  const double ticks = std::floor(controller_s / tick_s + 1e-9) - clock_lag_ticks;
  return epoch + std::max(0.0, ticks) * tick_s;
}

TEST(ControllerClock, UnderSimulatedTimeABacklogOfStatePacketsDoesNotShiftTheStamps) {
  ControllerClock clock;
  clock.setLocalClockFromController(true);
  std::mt19937 rng(11);
  std::discrete_distribution<int> lag({689, 5358, 2018, 1353, 898, 672, 526, 445, 361, 289});  // as measured
  const double epoch = 1.7e9, tick = 0.008;
  double worst_after = 0.0, worst_during = 0.0;
  for (int i = 0; i < 3000; ++i) {
    const double c = tick * i;
    double receipt_c = c;  // controller time at which the driver reads the packet
    // Packets of 0.5 s..1.0 s are read in one burst at 1.1 s; later ones at 20 s..20.3 s at 20.4 s.
    if (c >= 0.5 && c < 1.0) receipt_c = 1.1;
    if (c >= 20.0 && c < 20.3) receipt_c = 20.4;
    const double stamp = clock.map(c, simulatedNow(epoch, tick, receipt_c, lag(rng)));
    const double error = std::abs(stamp - (epoch + c));
    if (c > 14.0) worst_after = std::max(worst_after, error);  // the start-up burst is re-learnt after jump_after_s
    if (c >= 20.0 && c < 21.0) worst_during = std::max(worst_during, error);
  }
  EXPECT_LE(worst_after, tick + 1e-3);   // a tick early (the typical /clock lag, as above)
  EXPECT_LE(worst_during, tick + 1e-3);  // plus at most the slew (1 ms/s) over the burst
  EXPECT_LE(clock.offsetJumps(), 1u);    // at most for the start-up burst; the one at 20 s is a transient
  // The max filter this replaces kept the burst's 0.6 s for the rest of the run.
}

TEST(ControllerClock, UnderSimulatedTimeAShiftThatPersistsIsTaken) {
  ControllerClock::SimConfig sim;
  ControllerClock clock(1e-4, sim);
  clock.setLocalClockFromController(true);
  const double epoch = 1000.0, tick = 0.008;
  double stamp_at_5s = 0.0, stamp_at_30s = 0.0;
  for (int i = 0; i < 5000; ++i) {
    const double c = tick * i;
    const double shift = c >= 4.0 ? 0.1 : 0.0;  // e.g. the controller's clock was set: every sample moves by 0.1 s
    const double stamp = clock.map(c, epoch + c + shift);
    if (i == static_cast<int>(5.0 / tick)) stamp_at_5s = stamp - (epoch + c);
    if (i == static_cast<int>(30.0 / tick)) stamp_at_30s = stamp - (epoch + c);
  }
  EXPECT_LT(std::abs(stamp_at_5s), 0.01);  // slewing, not jumping, while it may be a backlog
  EXPECT_NEAR(stamp_at_30s, 0.1, 1e-9);    // the window quantile moved and stayed: taken
  EXPECT_EQ(clock.offsetJumps(), 1u);
}

}  // namespace
}  // namespace leaf_probe

namespace leaf_probe {
namespace {

TEST(ControllerClock, UnderSimulatedTimeADeclaredEpochIsExactWhateverTheLags) {
  ControllerClock clock;
  clock.setLocalClockFromController(true);
  clock.setDeclaredEpoch(1.7e9);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> lag(-8, 60);  // late /clock or a deep backlog: irrelevant with the epoch known
  for (int i = 0; i < 1000; ++i) {
    const double c = 0.008 * i;
    EXPECT_DOUBLE_EQ(clock.map(c, 1.7e9 + c + 0.008 * lag(rng)), 1.7e9 + c);
  }
  // Wall clock: the epoch means nothing there; the estimate is used.
  ControllerClock wall;
  wall.setDeclaredEpoch(5.0);
  EXPECT_DOUBLE_EQ(wall.map(1.0, 100.0), 100.0);
}

}  // namespace
}  // namespace leaf_probe
