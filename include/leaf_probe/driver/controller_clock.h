// Maps the controller's timestamps (seconds since it started) to the local clock (ROS time: wall or simulated).
//
// Wall clock: the offset is the smallest (local receipt time - controller time) seen, i.e. the sample with the least
// transport delay; it may creep up by drift_per_s per controller second (the two clocks drift), and is re-learnt when
// the controller clock runs backwards (the controller restarted).
//
// Simulated clock (/clock published by the controller itself): `now` is the last /clock message received, so a sample
// is epoch + (packet delay - /clock delay), and either delay can be the larger. Neither extreme is safe: the largest
// sample is a packet that sat in a backlog (one hiccup at start-up kept every stamp 0.56 s late for a whole job), the
// smallest is a late /clock. The offset follows a high quantile of a sliding window of samples instead, slew-limited
// so that a transient backlog moves the stamps by at most slew_s_per_s; a shift that persists for two windows is
// taken at once (and reported by offsetJumps()).
#pragma once

#include <cstddef>
#include <deque>

namespace leaf_probe {

class ControllerClock {
 public:
  struct SimConfig {
    double window_s = 2.0;       // controller seconds of samples in the window
    double quantile = 0.95;      // of the window's samples; above the typical /clock lag, below backlog spikes
    double slew_s_per_s = 1e-3;  // largest change of the offset per controller second while the window disagrees
    // A disagreement above jump_threshold_s lasting this long is taken at once (0: two windows; a backlog's samples
    // stay in the window for a window plus the backlog's own length).
    double jump_after_s = 0.0;
    double jump_threshold_s = 0.02;
  };

  explicit ControllerClock(double drift_per_s = 1e-4) : drift_per_s_(drift_per_s) {}
  ControllerClock(double drift_per_s, const SimConfig& sim) : drift_per_s_(drift_per_s), sim_(sim) {}

  /// Local time of the state stamped `controller_time_s`, received at `local_receipt_s`.
  double map(double controller_time_s, double local_receipt_s);
  bool valid() const { return valid_; }
  /// Under simulated time the local clock is the controller's own (/clock), which reaches us by another route than
  /// the state packets; see the class comment.
  void setLocalClockFromController(bool from_controller);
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
  // Simulated clock: (controller time, sample) in arrival order.
  std::deque<std::pair<double, double>> window_;
  double disagreement_s_ = 0.0;
  double far_since_s_ = -1.0;  // controller time since when |disagreement| > jump_threshold_s, or < 0
  size_t jumps_ = 0;
};

}  // namespace leaf_probe
