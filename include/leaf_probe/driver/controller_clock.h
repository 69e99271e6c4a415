// Maps the controller's timestamps (seconds since it started) to the local clock (ROS time: wall or simulated).
// The offset is the smallest (local receipt time - controller time) seen, i.e. the sample with the least transport
// delay; it may creep up by drift_per_s per controller second (the two clocks drift), and is re-learnt when the
// controller clock runs backwards (the controller restarted).
#pragma once

namespace leaf_probe {

class ControllerClock {
 public:
  explicit ControllerClock(double drift_per_s = 1e-4) : drift_per_s_(drift_per_s) {}
  /// Local time of the state stamped `controller_time_s`, received at `local_receipt_s`.
  double map(double controller_time_s, double local_receipt_s);
  bool valid() const { return valid_; }
  /// Under simulated time the local clock is the controller's own (/clock), which reaches us later than the state
  /// packets: then the sample with the LARGEST offset has the least delay, and the filter keeps the maximum.
  void setLocalClockFromController(bool from_controller) { local_from_controller_ = from_controller; }
  double offset_s() const { return offset_s_; }

 private:
  double drift_per_s_;
  double offset_s_ = 0.0;
  double last_controller_s_ = 0.0;
  bool valid_ = false;
  bool local_from_controller_ = false;
};

}  // namespace leaf_probe
