#include "leaf_probe/driver/controller_clock.h"

#include <algorithm>

namespace leaf_probe {

double ControllerClock::map(double controller_time_s, double local_receipt_s) {
  const double sample = local_receipt_s - controller_time_s;
  if (!valid_ || controller_time_s < last_controller_s_) {
    offset_s_ = sample;
    valid_ = true;
  } else {
    const double drift = drift_per_s_ * (controller_time_s - last_controller_s_);
    offset_s_ = local_from_controller_ ? std::max(sample, offset_s_ - drift) : std::min(sample, offset_s_ + drift);
  }
  last_controller_s_ = controller_time_s;
  return controller_time_s + offset_s_;
}

}  // namespace leaf_probe
