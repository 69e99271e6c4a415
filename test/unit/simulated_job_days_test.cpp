// Days of one study in process: two jobs on the same (growing, turned) plant into one SQLite study. The leaves keep
// their ids, every job has its own id and clock times, and every stored reading came from the leaf it is stored
// for (the simulated instrument reads the TRUE leaf under the TRUE tip).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "leaf_probe/sim/simulated_job.h"
#include "leaf_probe/study/study_db.h"

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;
constexpr int kTestRoadmapNodes = 1500;

TEST(SimulatedJobDays, LeavesKeepTheirIdsAndEveryReadingIsOfItsLeaf) {
  const fs::path dir = fs::temp_directory_path() / "leaf_probe_simulated_job_days";
  fs::remove_all(dir);
  const std::string study = (dir / "study.sqlite").string();
  // One pot (unlike the mock-up's row: another seed and more leaves), so the job's one plant is one plant.
  fs::create_directories(dir);
  const std::string scene = (dir / "one_pot.yaml").string();
  std::ofstream(scene) << R"(scene:
  name: one_pot_days
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
    wall_thickness_m: 0.05
    open_front: true
    mobile_base: true
    mobile_base_min_m: [-0.40, -0.35, -0.60]
    mobile_base_max_m: [0.40, 0.35, -0.01]
  pots:
    - {position_m: [0.85, 0.05], diameter_m: 0.28, height_m: 0.20, plant: {species: artificial, seed: 31}}
)";
  std::vector<SimulatedJobResult> days;
  for (int day = 0; day < 2; ++day) {
    SimulatedJobOptions o;
    o.out = (dir / ("day" + std::to_string(day))).string();
    o.roadmap_nodes = kTestRoadmapNodes;
    o.plants = 1;
    o.report = false;
    o.study = study;
    o.scene = scene;
    o.day = day;
    o.world_overrides = [](WorldConfig& w) { w.seed = 21; };
    o.job_overrides = [](ProbeJobConfig& c) { c.max_candidates_per_segment = 2; };
    auto run = runSimulatedJob(o);
    ASSERT_TRUE(run.ok()) << run.error();
    EXPECT_EQ(run->audit.colliding_paths, 0u) << run->report;
    days.push_back(std::move(*run));
  }
  // Each job its own id; every row carries a clock time and, probed, a leaf id and a reading of its true leaf.
  ASSERT_FALSE(days[0].summary.attempts.empty());
  const std::string job0 = days[0].summary.attempts.front().job_id, job1 = days[1].summary.attempts.front().job_id;
  EXPECT_NE(job0, job1);
  std::map<int64_t, std::set<std::string>> true_leaves_of_id;
  std::map<int, std::set<int64_t>> probed_ids;  // day -> leaf ids probed
  for (int d = 0; d < 2; ++d) {
    for (const ProbeAttempt& a : days[d].summary.attempts) {
      EXPECT_TRUE(isIsoUtc(a.time_utc)) << a.time_utc;
      if (a.outcome != ProbeOutcome::kProbed) continue;
      EXPECT_GE(a.leaf_id, 0) << "a probed attempt without a leaf id";
      ASSERT_TRUE(a.reading.has_value()) << "a probed attempt without a reading";
      EXPECT_TRUE(a.reading->scalar("chlorophyll_index").has_value());
      EXPECT_FALSE(a.true_leaf.empty()) << "the instrument read no true leaf";
      true_leaves_of_id[a.leaf_id].insert(a.true_leaf);
      probed_ids[d].insert(a.leaf_id);
    }
  }
  // A stable id names one true leaf, whatever the day.
  for (const auto& [id, leaves] : true_leaves_of_id) {
    EXPECT_EQ(leaves.size(), 1u) << "leaf id " << id << " holds readings of " << leaves.size() << " true leaves";
  }
  // Most leaves probed on day 0 are probed again on day 1 under the same id.
  size_t again = 0;
  for (int64_t id : probed_ids[0]) again += probed_ids[1].count(id);
  ASSERT_GE(probed_ids[0].size(), 3u);
  EXPECT_GE(2 * again, probed_ids[0].size()) << again << " of " << probed_ids[0].size() << " probed again";

  // The study holds both jobs, their readings and the leaves' series.
  auto db = study::StudyDb::open(study, "", study::Mode::kRead);
  ASSERT_TRUE(db.ok()) << db.error();
  auto jobs = db->jobs();
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), 2u);
  for (const study::JobRecord& j : *jobs) {
    EXPECT_TRUE(isIsoUtc(j.started_utc));
    EXPECT_TRUE(isIsoUtc(j.ended_utc)) << "job " << j.job_id << " never ended";
  }
  auto stored = db->attempts(job1);
  ASSERT_TRUE(stored.ok()) << stored.error();
  size_t readings = 0, probed_rows = 0;
  for (const study::StoredAttempt& a : *stored) readings += a.measurement.has_value();
  for (const ProbeAttempt& a : days[1].summary.attempts) probed_rows += a.outcome == ProbeOutcome::kProbed;
  EXPECT_EQ(readings, probed_rows) << "one stored reading per probe";
  EXPECT_GT(readings, 0u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace leaf_probe
