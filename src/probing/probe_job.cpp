#include "leaf_probe/probing/probe_job.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

#include <pcl/io/pcd_io.h>

#include "leaf_probe/common/format.h"
#include "leaf_probe/common/stopwatch.h"
#include "leaf_probe/probing/segmentation_export.h"

namespace leaf_probe {

namespace {

constexpr int kViewRotations = 12;

using Clock = std::chrono::steady_clock;

/// Segments that hold at least one probing candidate.
size_t segmentsWithCandidates(const LeafSegmentation& segmentation) {
  std::set<uint32_t> ids;
  for (const ProbeTarget& c : segmentation.candidates) ids.insert(c.segment);
  return ids.size();
}

/// Camera pose looking from `eye` at `target` (optical frame: z forward),
/// rolled by `roll_rad` about z.
Isometry lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll_rad) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d helper = std::abs(z.z()) < 0.95 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x0 = helper.cross(z).normalized();
  const Eigen::Vector3d x = Eigen::AngleAxisd(roll_rad, z) * x0;
  Isometry T = Isometry::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

}  // namespace

ProbeJob::ProbeJob(const ProbeJobConfig& config, const ProbeSpec& probe, const ArmModel& arm,
                   const JointLimits& preferred, const SensingUnitFrames& frames, MotionPlanner& planner,
                   LeafSegmentationProvider& segmenter, ChamberHardware& hardware, ResultsLog& log, ProbeJobHooks hooks)
    : config_(config),
      frames_(frames),
      segmenter_(segmenter),
      hardware_(hardware),
      log_(log),
      events_(std::move(hooks)),
      motion_(config_, arm, frames.tip_in_flange_m, planner, hardware, events_),
      scanner_(config_, frames.T_flange_profilometer, motion_, events_),
      probing_(config_, probe, preferred, frames.tip_in_flange_m, motion_, log, events_) {}

std::string ProbeJob::resultsDir() const { return std::filesystem::path(log_.path()).parent_path().string(); }

Status ProbeJob::mapChamber(ProbeJobSummary& summary, std::vector<Eigen::Vector3d>& map_points,
                            std::optional<KinectSpace>& kinect) {
  std::string octomap_binary;
  for (size_t v = 0; v < config_.views.size(); ++v) {
    const ImagingView& view = config_.views[v];
    // The roll about the optical axis is free: take the collision-free solution
    // nearest to the current joints.
    std::vector<Isometry> flange_poses;
    for (int roll = 0; roll < kViewRotations; ++roll) {
      const Isometry T_base_camera = lookAt(view.eye_m, view.target_m, 2.0 * M_PI * roll / kViewRotations);
      flange_poses.push_back(T_base_camera * frames_.T_flange_kinect.inverse());
    }
    const std::optional<JointVector> q_view = motion_.nearestValidSolution(flange_poses);
    if (!q_view) return Error{"imaging view " + std::to_string(v + 1) + " is unreachable or in collision"};
    const PlannedMove move = motion_.planMove(*q_view);
    if (!move.ok()) return Error{"no path to imaging view " + std::to_string(v + 1) + ": " + move.error};
    if (auto status = motion_.execute(move.path, "move to imaging view " + std::to_string(v + 1)); !status)
      return status;
    auto view_update = hardware_.captureView();
    if (!view_update) return Error{"Kinect view " + std::to_string(v + 1) + ": " + view_update.error()};
    // What the arm has seen so far is an obstacle for the next move.
    motion_.setObstacles(view_update->map_points);
    octomap_binary = std::move(view_update->octomap_binary);
    std::string joints;
    for (int j = 0; j < kNumJoints; ++j) joints += (j ? " " : "") + formatFixed((*q_view)[j], 2);
    events_.say("mapping: view " + std::to_string(v + 1) + "/" + std::to_string(config_.views.size()) + " at q [" +
                joints + "], " + std::to_string(view_update->view_points) + " points (" +
                std::to_string(view_update->flying_pixels) + " flying pixels, " +
                std::to_string(view_update->self_filtered) + " on the robot or the chamber removed), map " +
                std::to_string(motion_.obstacles().size()) + " points");
  }
  map_points = motion_.obstacles();
  summary.map_points = map_points.size();
  // Without the Kinect's seen space the profilometer's shadows stay unknown even where the Kinect looked: safe, but
  // leaves under others are not probed. Said, not fatal.
  if (auto space = KinectSpace::fromOctomapBinary(octomap_binary)) {
    kinect = std::move(*space);
    // Beside the map's points, its OctoMap (octovis, octomap_server): what the Kinect saw free, occupied, or not.
    const std::string bt_file = (std::filesystem::path(resultsDir()) / "chamber_map.bt").string();
    std::ofstream bt(bt_file, std::ios::binary);
    if (!bt.write(octomap_binary.data(), static_cast<std::streamsize>(octomap_binary.size()))) {
      events_.warn("could not write " + bt_file);
    }
  } else if (config_.coverage.shadow_depth_m > 0.0) {
    events_.warn("mapping: " + space.error() + "; space under leaves that no line saw stays blocked");
  }
  // The results folder keeps the clouds the job used.
  const std::string map_file = (std::filesystem::path(resultsDir()) / "chamber_map.pcd").string();
  pcl::PointCloud<pcl::PointXYZ> map_cloud;
  for (const Eigen::Vector3d& p : map_points) map_cloud.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  if (map_cloud.empty()) return Error{"the chamber map is empty (is the Kinect seeing anything?)"};
  try {  // PCL throws when the file cannot be opened
    if (pcl::io::savePCDFileBinary(map_file, map_cloud) != 0) events_.warn("could not write " + map_file);
  } catch (const std::exception& e) {
    events_.warn("could not write " + map_file + " (" + e.what() + ")");
  }
  return Status::Ok();
}

Result<std::vector<PlantBox>> ProbeJob::separatePlants(ProbeJobSummary& summary,
                                                       const std::vector<Eigen::Vector3d>& map_points) {
  const auto t = Clock::now();
  std::vector<Eigen::Vector3f> map_f;
  map_f.reserve(map_points.size());
  for (const auto& p : map_points) map_f.push_back(p.cast<float>());
  PlantSeparationRequest request;
  request.num_plants = config_.num_plants;
  auto separation = leaf_probe::separatePlants(map_f, request, config_.plants, config_.separation);
  if (!separation) return separation.failure();
  const std::vector<PlantBox>* boxes = &separation->plants;
  for (const std::string& w : separation->warnings) events_.say("plants: WARNING: " + w);
  if (separation->method == PlantSeparationMethod::kConnectivity) {
    for (const PotInfo& pot : separation->pots) {
      events_.say("plants: pot at (" + formatFixed(pot.centre_m.x(), 3) + ", " + formatFixed(pot.centre_m.y(), 3) +
                  ") radius " + formatFixed(pot.radius_m, 3) + " m, rim z " + formatFixed(pot.rim_z_m, 3) + " m, " +
                  std::to_string(pot.stems_m.size()) + (pot.stem_seen ? " stem(s)" : " base (no stem seen)") +
                  " -> plant " + std::to_string(pot.plant));
    }
    events_.say("plants: " + std::to_string(separation->unassigned_points) +
                " map points in the crop box joined to no stem (unassigned)");
  } else if (const int seen = countSeparatePlants(map_f, config_.plants); seen > config_.num_plants) {
    // k-means returns as many plants as asked for. More groups separated by clear gaps than plants means a wrong
    // --plants or something else inside the crop box (a wall strip, a stray object); fewer proves nothing (pots and
    // leaves of neighbouring plants touch), so only more is reported.
    events_.say("plants: WARNING: asked for " + std::to_string(config_.num_plants) + " plants, but the map shows " +
                std::to_string(seen) + " groups of points " + formatFixed(config_.plants.separation_gap_m * 100.0, 0) +
                " cm or more apart from above; check --plants, or the crop box for a "
                "wall or stray object inside it");
  }
  summary.plant_separation_ms = secondsSince(t) * 1e3;
  if (events_.hooks().plants_found) events_.hooks().plants_found(*boxes);
  events_.say("plants: " + std::to_string(boxes->size()) + " found by " + toString(separation->method) + " in " +
              formatFixed(summary.plant_separation_ms, 1) + " ms");
  for (const PlantBox& b : *boxes) {
    events_.say("plants: " + std::to_string(b.id) + ": box (" + formatFixed(b.min_m.x(), 2) + ", " +
                formatFixed(b.min_m.y(), 2) + ", " + formatFixed(b.min_m.z(), 2) + ") .. (" +
                formatFixed(b.max_m.x(), 2) + ", " + formatFixed(b.max_m.y(), 2) + ", " + formatFixed(b.max_m.z(), 2) +
                "), " + std::to_string(b.points) + " points");
  }
  return *boxes;
}

void ProbeJob::segmentLeaves(ProbeJobSummary& summary, const std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans) {
  for (size_t i = 0; i < summary.plants.size(); ++i) {
    // Extra views added to the scan: its top passes alone are segmented first, for the before/after figures.
    ExtraViewsResult& extra = summary.plants[i].extra_views;
    if (const auto* top = scanner_.topPassScan(summary.plants[i].box.id)) {
      auto before = segmenter_.segment(*top, static_cast<uint32_t>(summary.plants[i].box.id));
      if (before) {
        extra.segments_before = static_cast<int>(before->segments.size());
        extra.segments_with_candidates_before = static_cast<int>(segmentsWithCandidates(*before));
      }
    }
    auto segmentation = segmenter_.segment(scans[i], static_cast<uint32_t>(summary.plants[i].box.id));
    if (!segmentation) {
      events_.say("leaves: plant " + std::to_string(i) + ": " + segmentation.error());
      summary.leaf_segmentation_ms.push_back(0.0);
      continue;
    }
    summary.plants[i].segmentation = std::move(*segmentation);
    const LeafSegmentation& s = summary.plants[i].segmentation;
    summary.leaf_segmentation_ms.push_back(s.timings.total_ms);
    if (events_.hooks().plant_segmented) events_.hooks().plant_segmented(summary.plants[i]);
    events_.say("leaves: plant " + std::to_string(i) + ": " + std::to_string(s.segments.size()) + " segments, " +
                std::to_string(s.candidates.size()) + " candidates in " + formatFixed(s.timings.total_ms, 1) + " ms" +
                (s.empty_reason.empty() ? "" : " (" + s.empty_reason + ")"));
    if (extra.segments_before >= 0) {
      events_.say("leaves: plant " + std::to_string(i) + ": with its extra views " +
                  std::to_string(extra.segments_before) + " -> " + std::to_string(s.segments.size()) + " segments, " +
                  std::to_string(extra.segments_with_candidates_before) + " -> " +
                  std::to_string(segmentsWithCandidates(s)) + " with a candidate");
    }
  }
  std::vector<PlantSegmentation> exported;  // for the report's Figure 10
  for (const PlantResult& plant : summary.plants) exported.push_back({plant.box.id, &plant.segmentation});
  if (auto status = writeLeafSegmentations(resultsDir(), exported); !status) {
    events_.warn(status.error());
  }
}

Result<ProbeJobSummary> ProbeJob::run() {
  ProbeJobSummary summary;
  motion_.setHome(hardware_.joints());

  // Stage 1: map the chamber from the Kinect views.
  events_.report(JobStageEvent::Stage::kMapping);
  auto t = Clock::now();
  std::vector<Eigen::Vector3d> map_points;
  std::optional<KinectSpace> kinect;
  // A job's map is its own: the mapper forgets whatever an earlier job left in it.
  if (auto status = hardware_.newMap(); !status) return Error{"mapping: " + status.error(), status.code()};
  if (auto status = mapChamber(summary, map_points, kinect); !status)
    return Error{"mapping: " + status.error(), status.code()};
  summary.mapping_s = secondsSince(t);
  // Stage 2: one box per plant.
  events_.report(JobStageEvent::Stage::kSeparating);
  auto boxes = separatePlants(summary, map_points);
  if (!boxes) return Error{"plant separation: " + boxes.error()};
  // Stage 3: profilometer sweeps over each plant, fused with the map.
  std::vector<pcl::PointCloud<pcl::PointXYZ>> scans;
  events_.report(JobStageEvent::Stage::kScanning, 0, static_cast<int>(boxes->size()));
  scanner_.setKinectSpace(std::move(kinect));
  if (auto status = scanner_.scanPlants(summary, *boxes, scans); !status) {
    return Error{"scanning " + status.error(), status.code()};
  }
  scanner_.fuse(summary, map_points, scans);
  if (config_.scan_strict && !events_.warnings().empty()) {
    std::string why;
    for (const std::string& w : events_.warnings()) why += (why.empty() ? "" : "; ") + w;
    const Status home = motion_.returnHome();
    return Error{"scanning degraded, stopped (scanning.strict / --strict): " + why +
                     (home ? "" : "; returning home: " + home.error()),
                 ErrorCode::kFailed};
  }
  // Stage 4: leaf segments and probing candidates per plant.
  events_.report(JobStageEvent::Stage::kSegmenting, 0, static_cast<int>(boxes->size()));
  segmentLeaves(summary, scans);
  // Leaf identity (a study): stable leaf ids for today's segments, before any attempt is written.
  if (events_.hooks().identify) {
    if (auto status = events_.hooks().identify(summary.plants); !status) {
      return Error{"leaf identity: " + status.error()};
    }
  }
  // Stage 5: probe every segment that can be reached.
  if (auto status = probing_.run(summary); !status) return Error{"probing: " + status.error(), status.code()};
  events_.report(JobStageEvent::Stage::kFinishing);
  if (auto status = motion_.returnHome(); !status) return Error{"returning home: " + status.error()};
  summary.validator_rejections = motion_.validatorRejections();
  summary.robot_motion_s = motion_.robotMotionS();
  summary.attempts = log_.attempts();
  summary.warnings = events_.warnings();
  return summary;
}

}  // namespace leaf_probe
