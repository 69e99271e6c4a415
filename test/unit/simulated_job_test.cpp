// The whole probing job against the simulated mock-up chamber, end to end, scored against ground truth: it must
// probe most leaf segments, never touch the true scene, place the probe accurately, and resume without redoing.
#include "leaf_probe/sim/simulated_job.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;
constexpr int kTestRoadmapNodes = 1500;  // smaller than the default 5000: builds in seconds, still connects

class SimulatedJobTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    out_ = (fs::temp_directory_path() / "leaf_probe_simulated_job_test").string();
    fs::remove_all(out_);
    result_ = new Result<SimulatedJobResult>(runSimulatedJob(options()));
  }
  static void TearDownTestSuite() {
    delete result_;
    fs::remove_all(out_);
  }
  static SimulatedJobOptions options() {
    SimulatedJobOptions o;
    o.out = out_;
    o.roadmap_nodes = kTestRoadmapNodes;
    o.job_overrides = [](ProbeJobConfig& c) { c.max_candidates_per_segment = 3; };
    return o;
  }
  static std::string out_;
  static Result<SimulatedJobResult>* result_;
};
std::string SimulatedJobTest::out_;
Result<SimulatedJobResult>* SimulatedJobTest::result_ = nullptr;

TEST_F(SimulatedJobTest, ProbesMostSegmentsWithoutTouchingThePlants) {
  ASSERT_TRUE(result_->ok()) << result_->error();
  const SimulatedJobResult& r = **result_;
  EXPECT_EQ(r.summary.plants.size(), 4u);
  EXPECT_GE(r.summary.segments, 20u);
  // The paper probed 16 of 35 segments; the same scene must do better.
  EXPECT_GE(2 * r.summary.segments_probed, r.summary.segments) << r.report;
  EXPECT_GT(r.audit.paths, r.summary.segments_probed * 3) << "every probe is a move, an approach and a retreat";
  EXPECT_EQ(r.audit.colliding_paths, 0u) << r.report;
  // Nothing was lost or blocked in the default world: the job is not degraded.
  EXPECT_TRUE(r.summary.warnings.empty()) << r.report;
}

TEST_F(SimulatedJobTest, ProbesArePlacedAtTheStandOffAlongTheTrueNormal) {
  // Against the honest world (config/sim.yaml: true mounts mm off the CAD values, encoder offsets, the controller's
  // own sweep profile, profilometer start delay and jitter), with the calibration files the job believes.
  ASSERT_TRUE(result_->ok()) << result_->error();
  std::vector<double> angles;
  double position_sum = 0.0;
  size_t probed = 0;
  for (const ProbeAttempt& a : (*result_)->summary.attempts) {
    if (a.outcome != ProbeOutcome::kProbed) continue;
    ++probed;
    ASSERT_TRUE(a.position_error_m.has_value()) << "probed target off every true leaf: " << a.reason;
    EXPECT_LT(*a.position_error_m, 0.003);
    position_sum += *a.position_error_m;
    angles.push_back(*a.angle_error_deg);
  }
  ASSERT_GT(probed, 0u);
  EXPECT_LT(position_sum / probed, 0.0015) << "the paper's 1.5 mm";
  std::sort(angles.begin(), angles.end());
  // Against the mean true normal over the probe's footprint on the coarse simulated leaf sheets; sweeps in opposite
  // directions disagree by twice the start delay times the speed (0.8 mm), which roughens the fused normals.
  EXPECT_LT(angles[angles.size() / 2], 2.5);
}

TEST_F(SimulatedJobTest, ReportsTheOrderAndMotionTimeOfEveryProbeMove) {
  ASSERT_TRUE(result_->ok()) << result_->error();
  EXPECT_EQ((*result_)->summary.order, VisitOrderKind::kShortest);  // config/job.yaml
  for (const ProbeAttempt& a : (*result_)->summary.attempts) {
    if (a.outcome != ProbeOutcome::kProbed) continue;
    EXPECT_GT(a.motion_s, 0.0);
    EXPECT_EQ(a.long_move.empty(), a.tool_travel_m <= 1.0) << a.long_move;  // job.long_move_m
  }
  std::ifstream json(out_ + "/summary.json");
  const std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"order\": \"shortest\""), std::string::npos);
  EXPECT_NE(text.find("\"motion_s\": {\"total\": "), std::string::npos);
  EXPECT_GT((*result_)->summary.robot_motion_s, 0.0);
}

TEST(ProbeJobConfig, UnknownOrderNameIsAnError) {
  auto bad = loadProbeJobConfig(YAML::Load("job: {order: fastest, mapping: {views: [{eye_m: [0.45, 0, 0.75], "
                                           "target_m: [0.85, 0, -0.3]}]}}"),
                                "job.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("order"), std::string::npos) << bad.error();
  auto good = loadProbeJobConfig(YAML::Load("job: {order: paper, mapping: {views: [{eye_m: [0.45, 0, 0.75], "
                                            "target_m: [0.85, 0, -0.3]}]}}"),
                                 "job.yaml");
  ASSERT_TRUE(good.ok()) << good.error();
  EXPECT_EQ(good->order, VisitOrderKind::kPaper);
}

TEST_F(SimulatedJobTest, WritesTheResultsFolder) {
  ASSERT_TRUE(result_->ok()) << result_->error();
  for (const char* file : {"probe_attempts.csv", "chamber_map.pcd", "chamber_map.bt", "plant_0_scan.pcd", "summary.txt",
                           "summary.json", "ground_truth_leaves.ply", "plant_0_segments.pcd", "segments.csv",
                           "candidates.csv", "job.log", "report.html", "fig10_plant_0.png", "travel_per_move.png"}) {
    EXPECT_TRUE(fs::exists(fs::path(out_) / file)) << file;
  }
  EXPECT_NE((*result_)->report_tables.find("Table 4"), std::string::npos) << (*result_)->report_tables;
  // summary.txt: the figures, then one row per attempt.
  std::ifstream summary(fs::path(out_) / "summary.txt");
  std::string text((std::istreambuf_iterator<char>(summary)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("== probe attempts: " + std::to_string((*result_)->summary.attempts.size()) + " rows"),
            std::string::npos)
      << text;
  // job.log keeps a line for every attempt recorded.
  std::ifstream log(fs::path(out_) / "job.log");
  size_t attempt_lines = 0;
  for (std::string line; std::getline(log, line);) {
    attempt_lines += line.find("] probe ") != std::string::npos || line.find("] skipped: ") != std::string::npos;
  }
  EXPECT_EQ(attempt_lines, (*result_)->summary.attempts.size());
  auto rows = ResultsLog::readCsv((fs::path(out_) / "probe_attempts.csv").string());
  ASSERT_TRUE(rows.ok()) << rows.error();
  EXPECT_EQ(rows->size(), (*result_)->summary.attempts.size());
  for (const ProbeAttempt& row : *rows) {  // each row names the probe and the job (job_identity.yaml) it belongs to
    EXPECT_FALSE(row.probe.empty());
    // The job's own id: its UTC start and a random suffix ("20261223T201512Z-3fa0"), unique per job.
    EXPECT_EQ(row.job_id.size(), 21u) << row.job_id;
    EXPECT_EQ(row.job_id, rows->front().job_id);
    EXPECT_TRUE(isIsoUtc(row.time_utc)) << row.time_utc;
  }
}

TEST_F(SimulatedJobTest, ResumeKeepsEveryRowAndRedoesNothing) {
  ASSERT_TRUE(result_->ok()) << result_->error();
  const size_t before = (*result_)->summary.attempts.size();
  auto again_without_resume = runSimulatedJob(options());
  ASSERT_FALSE(again_without_resume.ok());
  EXPECT_NE(again_without_resume.error().find("resume"), std::string::npos) << again_without_resume.error();

  SimulatedJobOptions o = options();
  o.resume = true;
  auto resumed = runSimulatedJob(o);
  ASSERT_TRUE(resumed.ok()) << resumed.error();
  EXPECT_EQ(resumed->summary.attempts.size(), before);
  EXPECT_EQ(resumed->summary.segments_probed, (*result_)->summary.segments_probed);
}

TEST_F(SimulatedJobTest, SummarySaysWhatItWasMeasuredAgainst) {
  ASSERT_TRUE(result_->ok()) << result_->error();
  EXPECT_EQ((*result_)->calibration_files.size(), 3u) << "the job believes config/calibration/*.yaml";
  std::ifstream in(fs::path(out_) / "summary.json");
  std::stringstream json;
  json << in.rdbuf();
  for (const char* key :
       {"\"calibration\": {\"files\": [", "kinect_handeye.yaml", "\"world\": {\"tcp_error_mm\"", "\"kinect_error_mm\"",
        "\"profilometer_error_mm\"", "\"profilometer_error_deg\"", "\"start_delay_s\"", "\"jitter_s\"",
        "\"encoder_noise_rad\"", "\"profilometer_time_offset_s\"", "\"profilometer_time_offset_error_s\""}) {
    EXPECT_NE(json.str().find(key), std::string::npos) << key << " in " << json.str();
  }
}

TEST(SimulatedJob, AMissingCalibrationFileIsNamed) {
  SimulatedJobOptions o;
  o.out = (fs::temp_directory_path() / "leaf_probe_simulated_job_nocal").string();
  o.calibration_dir = (fs::temp_directory_path() / "leaf_probe_no_calibration_here").string();
  auto r = runSimulatedJob(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("tcp.yaml"), std::string::npos) << r.error();
  EXPECT_FALSE(fs::exists(fs::path(o.out) / "probe_attempts.csv"));
}

TEST(SimulatedJob, BadInputStopsBeforeTheArmMoves) {
  SimulatedJobOptions o;
  o.out = (fs::temp_directory_path() / "leaf_probe_simulated_job_bad").string();
  o.probe = "no_such_probe";
  auto unknown_probe = runSimulatedJob(o);
  ASSERT_FALSE(unknown_probe.ok());
  EXPECT_NE(unknown_probe.error().find("probes.yaml"), std::string::npos) << unknown_probe.error();
  o.probe.clear();
  o.order = "fastest";
  auto unknown_order = runSimulatedJob(o);
  ASSERT_FALSE(unknown_order.ok());
  EXPECT_NE(unknown_order.error().find("fastest"), std::string::npos) << unknown_order.error();
  o.order.clear();
  o.scene = "no_such_scene";
  EXPECT_FALSE(runSimulatedJob(o).ok());
  EXPECT_FALSE(fs::exists(fs::path(o.out) / "probe_attempts.csv"));
}

/// Plans in process until `gone` is set, then answers as a planner node that died would.
class VanishingPlanner : public MotionPlanner {
 public:
  /// `refused` counts the plans refused; it outlives the planner (the job owns and destroys it).
  VanishingPlanner(PrmcePlanner& planner, const bool& gone, int& refused)
      : local_(planner), gone_(gone), refused_(refused) {}
  Status clearOccupancy() override { return local_.clearOccupancy(); }
  Result<PointInsertStats> addObstaclePoints(const std::vector<Eigen::Vector3d>& points) override {
    return local_.addObstaclePoints(points);
  }
  Result<PointInsertStats> setObstaclePoints(const std::vector<Eigen::Vector3d>& points) override {
    return local_.setObstaclePoints(points);
  }
  PlanResult plan(const JointVector& start, const JointVector& goal) override {
    if (!gone_) return local_.plan(start, goal);
    ++refused_;
    PlanResult r;
    r.status = PlanStatus::kPlannerUnavailable;
    r.message = "service /plan_path is not available (is its node running?)";
    return r;
  }

 private:
  InProcessMotionPlanner local_;
  const bool& gone_;
  int& refused_;
};

TEST(SimulatedJob, LostLinesAreSweptAgainAndNeverTakenForFreeSpace) {
  SimulatedJobOptions o;
  o.out = (fs::temp_directory_path() / "leaf_probe_simulated_job_dropouts").string();
  o.roadmap_nodes = kTestRoadmapNodes;
  o.plants = 1;
  o.report = false;
  int retries = 0;
  o.job_overrides = [&retries](ProbeJobConfig& c) {
    c.max_candidates_per_segment = 1;
    c.scan_sweep_retries = retries;
  };
  std::vector<std::string> said;
  o.progress = [&](const std::string& line) { said.push_back(line); };
  auto count = [&](const std::string& text) {
    return std::count_if(said.begin(), said.end(),
                         [&](const std::string& s) { return s.find(text) != std::string::npos; });
  };
  auto warned = [](const SimulatedJobResult& r, const std::string& text) {
    return std::count_if(r.summary.warnings.begin(), r.summary.warnings.end(),
                         [&](const std::string& w) { return w.find(text) != std::string::npos; });
  };
  auto unobserved_points = [](const SimulatedJobResult& r) {
    size_t n = 0;
    for (const PlantResult& p : r.summary.plants) n += p.unobserved_points;
    return n;
  };
  auto run = [&](double probability, double fraction) {
    o.world_overrides = [=](WorldConfig& w) {
      w.profilometer_dropout_probability = probability;
      w.profilometer_dropout_fraction = fraction;
    };
    said.clear();
    fs::remove_all(o.out);
    return runSimulatedJob(o);
  };
  // Every sweep loses 30 % of its lines in a burst and nothing is swept again: the gaps stay unobserved, are
  // blocked for the planner and the validator, and the job says so; the arm never enters them.
  auto blocked = run(1.0, 0.3);
  ASSERT_TRUE(blocked.ok()) << blocked.error();
  EXPECT_EQ(blocked->audit.colliding_paths, 0u) << blocked->report;
  EXPECT_GT(unobserved_points(*blocked), 0u);
  EXPECT_GE(warned(*blocked, "that space is kept as an obstacle"), 1) << blocked->report;
  EXPECT_GE(warned(*blocked, "were not observed"), 1) << blocked->report;
  EXPECT_NE(blocked->report.find("DEGRADED"), std::string::npos) << blocked->report;
  std::ifstream json(o.out + "/summary.json");
  const std::string summary_json((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  EXPECT_NE(summary_json.find("\"degraded\": true"), std::string::npos) << summary_json;
  EXPECT_NE(summary_json.find("that space is kept as an obstacle"), std::string::npos) << summary_json;

  // Strict: the same degraded scan stops the job before any probing, with the warnings as the reason.
  o.strict = true;
  auto strict = run(1.0, 0.3);
  o.strict = false;
  ASSERT_FALSE(strict.ok()) << "a degraded scan went on under --strict";
  EXPECT_NE(strict.error().find("scanning degraded, stopped"), std::string::npos) << strict.error();
  EXPECT_NE(strict.error().find("were not observed"), std::string::npos) << strict.error();
  EXPECT_EQ(count("probing: segment"), 0) << "nothing is probed";

  // With the retries, the same loss is mostly filled by the next sweeps; whatever is left is blocked, never free.
  retries = 2;
  auto merged = run(1.0, 0.3);
  ASSERT_TRUE(merged.ok()) << merged.error();
  EXPECT_EQ(merged->audit.colliding_paths, 0u) << merged->report;
  EXPECT_GE(count("; sweeping it again (1 of 2)"), 1) << "no sweep lost lines: the dropout is not in force";
  EXPECT_GE(count(": complete on sweep "), 1) << "no later sweep filled a gap";
  EXPECT_LT(unobserved_points(*merged), unobserved_points(*blocked));
  EXPECT_GT(merged->summary.plants.at(0).scan_lines, blocked->summary.plants.at(0).scan_lines);

  // Without dropouts nothing is swept again, nothing is blocked and the job is not degraded.
  auto none = run(0.0, 0.3);
  ASSERT_TRUE(none.ok()) << none.error();
  EXPECT_EQ(count("sweeping it again"), 0);
  EXPECT_EQ(unobserved_points(*none), 0u);
  EXPECT_TRUE(none->summary.warnings.empty()) << none->report;
  fs::remove_all(o.out);
}

TEST(SimulatedJob, APlannerThatGoesAwayStopsTheJobAndResumeGoesOn) {
  SimulatedJobOptions o;
  o.out = (fs::temp_directory_path() / "leaf_probe_simulated_job_planner_gone").string();
  fs::remove_all(o.out);
  o.roadmap_nodes = kTestRoadmapNodes;
  o.plants = 1;
  o.report = false;
  o.job_overrides = [](ProbeJobConfig& c) { c.max_candidates_per_segment = 1; };
  bool gone = false;
  size_t recorded = 0;
  int refused = 0;
  bool made = false;
  o.observers.attempt_recorded = [&](const ProbeAttempt&, const AttemptMotion&) { gone = ++recorded >= 2; };
  o.motion_planner = [&](PrmcePlanner& p) {
    made = true;
    return std::make_unique<VanishingPlanner>(p, gone, refused);
  };
  auto stopped = runSimulatedJob(o);
  ASSERT_FALSE(stopped.ok()) << "the job went on without its planner";
  EXPECT_NE(stopped.error().find("planner unavailable"), std::string::npos) << stopped.error();
  EXPECT_NE(stopped.error().find("/plan_path"), std::string::npos) << stopped.error();
  ASSERT_TRUE(made);
  EXPECT_LE(refused, 1) << "no target after the first refusal is tried";
  // The two rows recorded before stay; the target the planner refused is not logged, so resume tries it.
  const std::string csv = (fs::path(o.out) / "probe_attempts.csv").string();
  auto rows = ResultsLog::readCsv(csv);
  ASSERT_TRUE(rows.ok()) << rows.error();
  ASSERT_EQ(rows->size(), 2u);

  o.resume = true;
  o.motion_planner = nullptr;
  o.observers.attempt_recorded = nullptr;
  auto resumed = runSimulatedJob(o);
  ASSERT_TRUE(resumed.ok()) << resumed.error();
  auto all = ResultsLog::readCsv(csv);
  ASSERT_TRUE(all.ok()) << all.error();
  ASSERT_GT(all->size(), 2u) << "resume probed nothing more";
  for (size_t i = 0; i < 2; ++i) EXPECT_EQ((*all)[i].key(), (*rows)[i].key()) << "row " << i << " changed";
  EXPECT_EQ(resumed->audit.colliding_paths, 0u);
  fs::remove_all(o.out);
}

}  // namespace
}  // namespace leaf_probe
