#include "leaf_probe/driver/controller_clock.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace leaf_probe {

void ControllerClock::setLocalClockFromController(bool from_controller) {
  if (from_controller != local_from_controller_) {
    valid_ = false;  // the other domain's offset means nothing here
    window_.clear();
  }
  local_from_controller_ = from_controller;
}

double ControllerClock::map(double controller_time_s, double local_receipt_s) {
  if (local_from_controller_ && declared_epoch_s_) {
    offset_s_ = *declared_epoch_s_;
    disagreement_s_ = 0.0;
    last_controller_s_ = controller_time_s;
    valid_ = true;
    return controller_time_s + offset_s_;
  }
  const double sample = local_receipt_s - controller_time_s;
  const bool restarted = valid_ && controller_time_s < last_controller_s_;
  if (!valid_ || restarted) {
    offset_s_ = sample;
    valid_ = true;
    window_.clear();
    far_since_s_ = -1.0;
    disagreement_s_ = 0.0;
    last_controller_s_ = controller_time_s;
    if (restarted) ++jumps_;
  }
  const double local = local_from_controller_ ? mapSim(controller_time_s, sample) : mapWall(controller_time_s, sample);
  last_controller_s_ = controller_time_s;
  return local;
}

double ControllerClock::mapWall(double controller_time_s, double sample) {
  const double drift = drift_per_s_ * (controller_time_s - last_controller_s_);
  offset_s_ = std::min(sample, offset_s_ + drift);
  return controller_time_s + offset_s_;
}

double ControllerClock::mapSim(double controller_time_s, double sample) {
  window_.emplace_back(controller_time_s, sample);
  while (!window_.empty() && controller_time_s - window_.front().first > sim_.window_s) window_.pop_front();
  std::vector<double> samples;
  samples.reserve(window_.size());
  for (const auto& entry : window_) samples.push_back(entry.second);
  const size_t k =
      std::min(samples.size() - 1, static_cast<size_t>(sim_.quantile * static_cast<double>(samples.size())));
  std::nth_element(samples.begin(), samples.begin() + static_cast<std::ptrdiff_t>(k), samples.end());
  const double target = samples[k];
  const bool learning = controller_time_s - window_.front().first < sim_.learn_s;

  disagreement_s_ = target - offset_s_;
  if (std::abs(disagreement_s_) > sim_.jump_threshold_s) {
    if (far_since_s_ < 0.0) far_since_s_ = controller_time_s;
  } else {
    far_since_s_ = -1.0;
  }
  if (learning) {
    offset_s_ = target;  // still learning: the first samples decide
  } else if (far_since_s_ >= 0.0 && controller_time_s - far_since_s_ >= sim_.jump_after_s) {
    offset_s_ = target;  // the whole window has moved: a real shift, not a backlog
    far_since_s_ = -1.0;
    ++jumps_;
  } else {
    const double step = sim_.slew_s_per_s * std::max(0.0, controller_time_s - last_controller_s_);
    offset_s_ += std::clamp(disagreement_s_, -step, step);
  }
  return controller_time_s + offset_s_;
}

}  // namespace leaf_probe
