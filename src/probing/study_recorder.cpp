#include "leaf_probe/probing/study_recorder.h"

#include <chrono>
#include <limits>

namespace leaf_probe {

namespace {

/// Where the plant stands: the centre of its box's footprint, at its lowest point (on the pot).
Eigen::Vector3d footprint(const PlantBox& box) {
  return Eigen::Vector3d(0.5 * (box.min_m.x() + box.max_m.x()), 0.5 * (box.min_m.y() + box.max_m.y()), box.min_m.z());
}

/// The known plant whose pot stands nearest `here` across the floor, within `radius_m`; null when none does.
const study::PlantRecord* nearestPot(const std::vector<study::PlantRecord>& known, const Eigen::Vector3d& here,
                                     double radius_m) {
  const study::PlantRecord* nearest = nullptr;
  double best = radius_m;
  for (const study::PlantRecord& p : known) {
    const double d = (p.pot_position_m - here).head<2>().norm();
    if (d <= best) {
      best = d;
      nearest = &p;
    }
  }
  return nearest;
}

study::MeasurementRecord toRecord(const InstrumentReading& r) {
  study::MeasurementRecord m;
  m.instrument = r.instrument;
  m.x_unit = r.x_unit;
  m.y_unit = r.y_unit;
  m.x_values = r.x;
  m.y_values = r.y;
  for (const ReadingScalar& s : r.scalars) m.scalars.emplace_back(s.name, s.value);
  m.raw_path = r.raw_file;
  m.time_utc = r.stamp_unix_s > 0.0 ? isoUtc(r.stamp_unix_s) : utcNow();
  return m;
}

/// The leaves of a plant's last scan, as the tracker takes them (a leaf without points is left out).
PlantLeaves leavesOf(const study::PlantHistory& history) {
  PlantLeaves before;
  before.points = history.scan.points_m;
  for (const study::ObservationRecord& o : history.observations) {
    TrackedSegment s;
    s.id = static_cast<uint32_t>(o.leaf_id);
    s.indices.assign(o.point_indices.begin(), o.point_indices.end());
    s.centroid = o.centroid_m;
    s.normal = o.normal;
    s.area_m2 = o.area_m2;
    if (!s.indices.empty()) before.segments.push_back(std::move(s));
  }
  return before;
}

/// Today's leaves into the study (today's scan is stored already): a matched segment is its known leaf, any other a
/// new leaf; each with its observation. Counts them in `identity`, fills `leaf_ids` (segment -> leaf).
Status recordObservations(study::StudyDb& db, const std::string& job_id, int64_t study_plant,
                          const LeafSegmentation& seg, const PlantLeaves& today,
                          const std::map<uint32_t, int64_t>& known_leaf_of_segment, PlantIdentity& identity,
                          std::map<uint32_t, int64_t>& leaf_ids) {
  std::map<uint32_t, const TrackedSegment*> tracked_of;
  for (const TrackedSegment& t : today.segments) tracked_of[t.id] = &t;
  for (const LeafSegmentInfo& info : seg.segments) {
    auto tracked_it = tracked_of.find(info.id);
    if (tracked_it == tracked_of.end()) continue;  // not a trackable segment (no points)
    const TrackedSegment& tracked = *tracked_it->second;
    int64_t leaf = 0;
    if (auto known = known_leaf_of_segment.find(info.id); known != known_leaf_of_segment.end()) {
      leaf = known->second;
      ++identity.matched;
    } else {
      auto created = db.newLeaf(study_plant, job_id);
      if (!created) return Error{created.error()};
      leaf = *created;
      ++identity.new_leaves;
    }
    leaf_ids[info.id] = leaf;
    study::ObservationRecord o;
    o.job_id = job_id;
    o.leaf_id = leaf;
    o.plant_id = study_plant;
    o.segment_id = static_cast<int>(info.id);
    o.centroid_m = tracked.centroid;
    o.normal = tracked.normal;
    o.area_m2 = info.area_m2;
    o.point_indices.assign(tracked.indices.begin(), tracked.indices.end());
    if (auto status = db.addObservation(o); !status) return status;
  }
  return Status::Ok();
}

/// The leaves probed in the matched job, at the spots probed then, mapped into today's frame (none without a match).
Result<std::map<uint32_t, std::optional<Eigen::Vector3d>>> revisitSpots(
    const study::StudyDb& db, const std::optional<study::PlantHistory>& history,
    const std::optional<LeafMatching>& matching) {
  std::map<uint32_t, std::optional<Eigen::Vector3d>> visit;
  if (history && matching) {
    auto attempts = db.attempts(history->scan.job_id);
    if (!attempts) return Error{attempts.error()};
    const Eigen::Isometry3d T_after_before = matching->registration.T_before_after.inverse();
    for (const LeafPair& p : matching->pairs) {
      for (const study::StoredAttempt& a : *attempts) {
        if (a.record.outcome != "probed" || a.record.leaf_id != static_cast<int64_t>(p.before_id)) continue;
        visit[p.after_id] = T_after_before * a.record.target_m;
      }
    }
  }
  return visit;
}

}  // namespace

Result<std::unique_ptr<StudyRecorder>> StudyRecorder::open(const std::string& path, StudyRecorderConfig config) {
  auto db = study::StudyDb::openOrCreate(path, config.chamber);
  if (!db) return Error{"study " + path + ": " + db.error(), ErrorCode::kInvalidInput};
  if (config.resume) {
    auto jobs = db->jobs();
    if (!jobs) return Error{"study " + path + ": " + jobs.error()};
    for (const study::JobRecord& j : *jobs) {
      if (j.job_id == config.job_id) return std::unique_ptr<StudyRecorder>(new StudyRecorder(std::move(*db), config));
    }
  }
  study::JobRecord job;
  job.job_id = config.job_id;
  job.config_hash = config.config_hash;
  job.started_utc = config.started_utc.empty() ? utcNow() : config.started_utc;
  job.status = "running";
  if (auto status = db->beginJob(job); !status) return Error{"study " + path + ": " + status.error()};
  return std::unique_ptr<StudyRecorder>(new StudyRecorder(std::move(*db), std::move(config)));
}

Result<int64_t> StudyRecorder::studyPlant(const PlantResult& plant, bool& created) {
  created = false;
  const Eigen::Vector3d here = footprint(plant.box);
  auto known = db_.plants();
  if (!known) return Error{known.error()};
  const study::PlantRecord* nearest = nearestPot(*known, here, config_.plant_match_radius_m);
  study::PlantRecord record;
  if (nearest) {
    record = *nearest;  // the pot as it stands today
  } else {
    created = true;
    record.label = "pot " + std::to_string(known->size() + 1);
  }
  record.pot_position_m = here;
  return db_.upsertPlant(record);
}

Result<std::vector<LeafToReach>> StudyRecorder::leavesToReach(const PlantBox& box) const {
  std::vector<LeafToReach> out;
  if (!config_.revisit) return out;
  auto known = db_.plants();
  if (!known) return Error{known.error()};
  const Eigen::Vector3d here = footprint(box);
  const study::PlantRecord* nearest = nearestPot(*known, here, config_.plant_match_radius_m);
  if (!nearest) return out;
  auto history = db_.lastPlantScan(nearest->id, config_.job_id);
  if (!history) return Error{history.error()};
  if (!*history) return out;
  auto attempts = db_.attempts((*history)->scan.job_id);
  if (!attempts) return Error{attempts.error()};
  std::set<int64_t> probed;
  for (const study::StoredAttempt& a : *attempts) {
    if (a.record.outcome == "probed" && a.record.leaf_id && a.record.plant_id == nearest->id) {
      probed.insert(*a.record.leaf_id);
    }
  }
  // The pot's move since then, across the floor only (its turn is what the registration finds, after the scan).
  Eigen::Vector3d moved = here - nearest->pot_position_m;
  moved.z() = 0.0;
  for (const study::ObservationRecord& o : (*history)->observations) {
    if (probed.count(o.leaf_id)) out.push_back({o.leaf_id, o.centroid_m + moved});
  }
  return out;
}

Status StudyRecorder::identifyPlant(PlantResult& plant) {
  PlantIdentity identity;
  identity.plant_box_id = plant.box.id;
  auto study_plant = studyPlant(plant, identity.new_plant);
  if (!study_plant) return Error{study_plant.error()};
  identity.study_plant = *study_plant;
  study_plant_of_box_[plant.box.id] = *study_plant;
  plant.leaf_ids.clear();
  const LeafSegmentation& seg = plant.segmentation;
  if (!seg.cloud || seg.segments.empty()) {
    identities_.push_back(identity);
    return Status::Ok();  // nothing seen to identify (the job says why elsewhere)
  }
  const PlantLeaves today = plantLeavesFromSegmentation(seg);

  auto history = db_.lastPlantScan(*study_plant, config_.job_id);
  if (!history) return Error{history.error()};
  std::map<uint32_t, int64_t> known_leaf_of_segment;  // today's segment -> known leaf
  std::optional<LeafMatching> matching;
  if (*history && !(*history)->observations.empty()) {
    const PlantLeaves before = leavesOf(**history);
    if (!before.segments.empty()) {
      auto m = matchLeaves(before, today, config_.tracking);
      if (!m) return Error{"plant " + std::to_string(plant.box.id) + ": leaf matching: " + m.error()};
      matching = std::move(*m);
      for (const LeafPair& p : matching->pairs) known_leaf_of_segment[p.after_id] = static_cast<int64_t>(p.before_id);
      identity.turn_deg = matching->registration.turn_deg;
      identity.fitness_rms_m = matching->registration.fitness_rms_m;
      identity.refusal = matching->registration.refusal;
      identity.matching_ms = matching->timings.total_ms;
      for (uint32_t missing : matching->missing_ids) {
        if (auto status = db_.markMissing(static_cast<int64_t>(missing)); !status) return status;
        ++identity.missing;
      }
    }
  }

  // Today's scan first: the observations refer to its points.
  study::PlantScanRecord scan;
  scan.job_id = config_.job_id;
  scan.plant_id = *study_plant;
  scan.points_m = today.points;
  if (auto status = db_.addPlantScan(scan); !status) return status;
  if (auto status = recordObservations(db_, config_.job_id, *study_plant, seg, today, known_leaf_of_segment, identity,
                                       plant.leaf_ids);
      !status) {
    return status;
  }

  if (config_.revisit) {
    auto visit = revisitSpots(db_, *history, matching);
    if (!visit) return visit.failure();
    plant.visit = std::move(*visit);
    plant.visit_tolerance_m = config_.revisit_tolerance_m;
  }
  identities_.push_back(identity);
  return Status::Ok();
}

Status StudyRecorder::identify(std::vector<PlantResult>& plants) {
  identities_.clear();
  for (PlantResult& plant : plants) {
    if (auto status = identifyPlant(plant); !status) {
      return Error{"plant " + std::to_string(plant.box.id) + ": " + status.error()};
    }
  }
  return Status::Ok();
}

Status StudyRecorder::record(const ProbeAttempt& attempt) {
  study::AttemptRecord a;
  a.job_id = config_.job_id;
  auto plant = study_plant_of_box_.find(attempt.plant_id);
  if (plant == study_plant_of_box_.end()) {
    return Error{"study: attempt on plant " + std::to_string(attempt.plant_id) + ", which was never identified"};
  }
  a.plant_id = plant->second;
  if (attempt.leaf_id >= 0) a.leaf_id = attempt.leaf_id;
  a.segment_id = attempt.segment_id;
  a.candidate_id = attempt.candidate_id;
  a.target_m = attempt.target_m;
  a.normal = attempt.normal;
  a.outcome = toString(attempt.outcome);
  a.reason = attempt.reason;
  a.time_utc = attempt.time_utc.empty() ? utcNow() : attempt.time_utc;
  a.position_error_m = attempt.position_error_m;
  a.angle_error_deg = attempt.angle_error_deg;
  std::optional<study::MeasurementRecord> m;
  // A trigger-only instrument ("none", no data) has nothing to store beyond the attempt.
  if (attempt.reading && !(attempt.reading->x.empty() && attempt.reading->scalars.empty())) {
    m = toRecord(*attempt.reading);
  }
  auto id = db_.recordAttempt(a, m);
  if (!id) return Error{"study: " + id.error()};
  return Status::Ok();
}

Status StudyRecorder::finish(const std::string& status, const std::string& summary_json) {
  return db_.endJob(config_.job_id, utcNow(), status, summary_json);
}

}  // namespace leaf_probe
