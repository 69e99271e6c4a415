// Maps the controller's timestamps (seconds since it started) to the local clock (ROS time: wall or simulated).
//
// Wall clock: the offset is the smallest (local receipt time - controller time) seen, i.e. the sample with the least
// transport delay; it may creep up by drift_per_s per controller second (the two clocks drift), and is re-learnt when
// the controller clock runs backwards (the controller restarted).
//
// Simulated clock (/clock published by the controller itself): `now` is the last /clock message received, so a sample
// is epoch + (packet delay - /clock delay), and either delay can be the larger. Neither extreme is safe: the largest
// sample is a packet that sat in a backlog (one hiccup at start-up kept every stamp 0.56 s late for a whole job), the
// smallest is a late /clock. The offset follows a quantile of a long sliding window of samples instead, slew-limited
// so that a transient backlog moves the stamps by at most slew_s_per_s; a shift that persists (jump_after_s) is taken
// at once and counted by offsetJumps().
#pragma once

#include <cstddef>
#include <deque>
#include <optional>

namespace leaf_probe {

class ControllerClock {
 public:
  struct SimConfig {
    // Samples of the last window_s controller seconds; their `quantile` is the target offset. Measured from the driver
    // on this machine (mockup job, time scale 4, load ~20): only 5 % of samples at the true offset, the mode one tick
    // (8 ms) below it (/clock 1-9 ticks late), backlogged packets above it in bursts. So an estimate sits about a tick
    // early; a controller that declares its clock epoch (setDeclaredEpoch) is mapped exactly instead.
    double window_s = 30.0;
    double quantile = 0.75;
    double learn_s = 2.0;        // until the window spans this long, the offset follows the target freely
    double slew_s_per_s = 1e-3;  // afterwards it moves at most this much per controller second towards the target
    double jump_threshold_s = 0.02;
    double jump_after_s = 10.0;  // a disagreement above jump_threshold_s lasting this long is taken at once
  };

  explicit ControllerClock(double drift_per_s = 1e-4) : drift_per_s_(drift_per_s) {}
  ControllerClock(double drift_per_s, const SimConfig& sim) : drift_per_s_(drift_per_s), sim_(sim) {}

  /// Local time of the state stamped `controller_time_s`, received at `local_receipt_s`.
  double map(double controller_time_s, double local_receipt_s);
  bool valid() const { return valid_; }
  /// Under simulated time the local clock is the controller's own (/clock), which reaches us by another route than
  /// the state packets; see the class comment.
  void setLocalClockFromController(bool from_controller);
  /// When the local clock is the controller's own and the controller declares the epoch (local = epoch + controller
  /// time, as the fake controller does for /clock), the mapping is exact and nothing is estimated.
  void setDeclaredEpoch(std::optional<double> epoch_s) { declared_epoch_s_ = epoch_s; }
  bool epochDeclared() const { return declared_epoch_s_.has_value(); }
  double offset_s() const { return offset_s_; }
  /// Window quantile minus the offset in use (simulated clock): how far the recent samples disagree with the stamps.
  double disagreement_s() const { return disagreement_s_; }
  /// Times the simulated-clock offset was re-learnt after a persistent shift (or a controller restart).
  size_t offsetJumps() const { return jumps_; }

 private:
  double mapWall(double controller_time_s, double sample);
  double mapSim(double controller_time_s, double sample);

  double drift_per_s_;
  SimConfig sim_;
  double offset_s_ = 0.0;
  double last_controller_s_ = 0.0;
  bool valid_ = false;
  bool local_from_controller_ = false;
  std::optional<double> declared_epoch_s_;
  // Simulated clock: (controller time, sample) in arrival order.
  std::deque<std::pair<double, double>> window_;
  double disagreement_s_ = 0.0;
  double far_since_s_ = -1.0;  // controller time since when |disagreement| > jump_threshold_s, or < 0
  size_t jumps_ = 0;
};

}  // namespace leaf_probe
