#include "leaf_probe/probing/job_events.h"

namespace leaf_probe {

void JobEvents::say(const std::string& text) const {
  if (hooks_.progress) hooks_.progress(text);
}

void JobEvents::detail(const std::string& text) const {
  if (hooks_.detail) {
    hooks_.detail(text);
  } else {
    say(text);
  }
}

void JobEvents::warn(const std::string& text) {
  say("warning: " + text);
  warnings_.push_back(text);
}

void JobEvents::report(JobStageEvent::Stage stage, int plant, int plants, int target, int targets, int plant_id,
                       int segment_id) const {
  if (!hooks_.stage) return;
  JobStageEvent e;
  e.stage = stage;
  e.plant = plant;
  e.plants = plants;
  e.target = target;
  e.targets = targets;
  e.plant_id = plant_id;
  e.segment_id = segment_id;
  e.attempted = attempted_;
  e.probed = segments_probed_;
  e.segments_done = segments_done_;
  e.segments_total = segments_total_;
  hooks_.stage(e);
}

void JobEvents::startProbing(size_t segments) {
  segments_total_ = segments;
  segments_done_ = 0;
}

size_t JobEvents::segmentFinished(bool probed) {
  ++segments_done_;
  if (probed) ++segments_probed_;
  return segments_done_;
}

}  // namespace leaf_probe
