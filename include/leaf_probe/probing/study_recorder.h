// A probing job's link to its study (docs/architecture.md section 10; study/study_db.h): the job is recorded in the
// study's SQLite file, today's leaf segments get the study's stable leaf ids, and every attempt with its reading is
// written in one transaction as soon as it ends.
//
// Leaf identity across jobs, per plant:
//  - the plant is the study's plant whose pot stands nearest the plant's footprint (pots are moved a centimetre or
//    two between days; a pot farther than plant_match_radius_m from every known one is a new plant);
//  - today's scan is registered to the plant's last stored scan (ICP about the pot's axis) and the segments are
//    assigned to the leaves of that job (perception/leaf_tracking.h); a new leaf gets a new id, a known leaf not seen
//    today is marked missing (never deleted);
//  - today's scan and its observations (with the points of each leaf) are stored for tomorrow.
// Revisit: only the leaves probed in the plant's last job are visited, at the spot probed then (within
// revisit_tolerance_m, mapped through the registration).
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/leaf_tracking.h"
#include "leaf_probe/probing/probe_job.h"
#include "leaf_probe/study/study_db.h"

namespace leaf_probe {

struct StudyRecorderConfig {
  std::string chamber;  ///< the chamber (scene) the study belongs to; another is refused
  std::string job_id;   ///< unique per job
  std::string config_hash;
  std::string started_utc;
  bool resume = false;                ///< the job may be in the study already (a resumed job goes on recording into it)
  double plant_match_radius_m = 0.1;  ///< pots stand ~0.3 m apart and move ~1-2 cm between days
  bool revisit = false;
  double revisit_tolerance_m = 0.005;  ///< the same spot on the leaf as last time, within this
  LeafTrackingConfig tracking;
};

/// What identify() found, per plant, for the log and the summary.
struct PlantIdentity {
  int plant_box_id = 0;     ///< this job's plant (PlantBox::id)
  int64_t study_plant = 0;  ///< the study's plant id
  bool new_plant = false;
  size_t matched = 0, new_leaves = 0, missing = 0;
  double turn_deg = 0.0, fitness_rms_m = 0.0, matching_ms = 0.0;
  std::string refusal;  ///< the registration's, when it was refused (PlantRegistration::refusal)
};

class StudyRecorder {
 public:
  /// Opens (or creates) the study for writing and records the job as running. Refuses a study of another chamber,
  /// one from a newer schema, and one another job writes to, naming why.
  static Result<std::unique_ptr<StudyRecorder>> open(const std::string& path, StudyRecorderConfig config);

  /// ProbeJobHooks::identify: stable leaf ids for every plant's segments (PlantResult::leaf_ids) and, with revisit,
  /// the segments to visit and their spots (PlantResult::visit).
  Status identify(std::vector<PlantResult>& plants);
  /// ProbeJobHooks::leaves_to_reach, with revisit: the leaves the last job probed on the study plant whose pot stands
  /// at `box` (as studyPlant matches it), each at that job's centroid moved with the pot; none without revisit, for a
  /// new plant or one never probed.
  Result<std::vector<LeafToReach>> leavesToReach(const PlantBox& box) const;
  /// Writes one attempt (and its reading) in one transaction.
  Status record(const ProbeAttempt& attempt);
  /// Ends the job: "done", "degraded", "failed" or "cancelled", with the summary.json text.
  Status finish(const std::string& status, const std::string& summary_json);

  const std::vector<PlantIdentity>& identities() const { return identities_; }
  const std::string& path() const { return db_.path(); }

 private:
  StudyRecorder(study::StudyDb db, StudyRecorderConfig config) : db_(std::move(db)), config_(std::move(config)) {}
  Result<int64_t> studyPlant(const PlantResult& plant, bool& created);
  Status identifyPlant(PlantResult& plant);

  study::StudyDb db_;
  StudyRecorderConfig config_;
  std::map<int, int64_t> study_plant_of_box_;  ///< PlantBox::id -> study plant id
  std::vector<PlantIdentity> identities_;
};

}  // namespace leaf_probe
