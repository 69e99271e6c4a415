// The job's link to its study: leaf ids that survive from one job to the next (a grown plant, its pot turned and
// moved), new and missing leaves, attempts with their readings, and revisit spots. Grown simulated plants with
// known leaves (test/support/grown_plant_scan.h).
#include "leaf_probe/probing/study_recorder.h"

#include <gtest/gtest.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <filesystem>
#include <map>
#include <set>

#include "../support/grown_plant_scan.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;
constexpr double kScoredLeafAreaM2 = 10e-4;  // leaves over 10 cm^2

LeafSegmenterConfig segmenterConfig() {
  const std::string path = packageDir() + "/config/perception.yaml";
  auto yaml = loadYamlFile(path);
  EXPECT_TRUE(yaml.ok());
  auto config = loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], path);
  EXPECT_TRUE(config.ok()) << config.error();
  config->auto_resolution = true;  // 0.3 mm noise, 1 mm spacing: as segment_leaves --auto
  return *config;
}

/// One job's plant: segmented, with the true leaf that holds most of each segment.
struct Day {
  PlantResult plant;
  std::map<uint32_t, int> truth;  ///< segment id -> true leaf (-1 stem, -2 pot)
  std::map<int, double> area_m2;  ///< true leaf -> area
};

Day scanAndSegment(const SceneConfig& scene, unsigned seed) {
  Day day;
  const test::DayScan scan = test::scanDay(scene, seed);
  pcl::PointCloud<pcl::PointXYZ> cloud;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (const auto& p : scan.points) {
    cloud.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    lo = lo.cwiseMin(p.cast<double>());
    hi = hi.cwiseMax(p.cast<double>());
  }
  auto segmentation = LeafSegmenter(segmenterConfig()).segment(cloud);
  EXPECT_TRUE(segmentation.ok()) << segmentation.error();
  day.plant.box.id = 0;
  day.plant.box.min_m = lo;
  day.plant.box.max_m = hi;
  day.plant.segmentation = std::move(*segmentation);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud.makeShared());
  for (const auto& s : day.plant.segmentation.segments) {
    std::map<int, int> votes;
    for (int i : s.indices) {
      pcl::Indices nearest(1);
      std::vector<float> sqr(1);
      tree.nearestKSearch((*day.plant.segmentation.cloud)[i], 1, nearest, sqr);
      ++votes[scan.labels[nearest[0]]];
    }
    day.truth[s.id] =
        std::max_element(votes.begin(), votes.end(), [](auto& a, auto& b) { return a.second < b.second; })->first;
  }
  day.area_m2 = scan.leaf_area_m2;
  return day;
}

StudyRecorderConfig jobConfig(const std::string& job_id, const std::string& started_utc) {
  StudyRecorderConfig c;
  c.chamber = "tracking";
  c.job_id = job_id;
  c.started_utc = started_utc;
  return c;
}

class StudyRecorderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("study_recorder_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    PlantSpec plant;
    plant.species = "artificial";
    plant.seed = 11;
    plant.leaf_count = 7;  // unlike the mock-up's plants
    scene_ = test::onePotScene(plant);
    world_.seed = 5;
    world_.pot_turn_deg = 25.0;
    world_.pot_shift_m = 0.01;
  }
  void TearDown() override { fs::remove_all(dir_); }
  Day day(int d) {
    world_.day = d;
    return scanAndSegment(sceneOnDay(scene_, world_), 100 + d);
  }
  std::string path() const { return (dir_ / "study.sqlite").string(); }

  fs::path dir_;
  SceneConfig scene_;
  WorldConfig world_;
};

TEST_F(StudyRecorderTest, TheSameLeavesKeepTheirIdsFromOneJobToTheNext) {
  Day d0 = day(0), d1 = day(1);
  std::map<int, int64_t> id_of_true_leaf;  // day 0: true leaf -> study leaf id
  {
    auto recorder = StudyRecorder::open(path(), jobConfig("job-0", "2026-12-01T08:00:00.000Z"));
    ASSERT_TRUE(recorder.ok()) << recorder.error();
    std::vector<PlantResult> plants{d0.plant};
    ASSERT_TRUE((*recorder)->identify(plants).ok());
    ASSERT_EQ((*recorder)->identities().size(), 1u);
    EXPECT_TRUE((*recorder)->identities()[0].new_plant);
    EXPECT_EQ(plants[0].leaf_ids.size(), d0.plant.segmentation.segments.size()) << "every segment gets an id";
    for (const auto& [segment, leaf] : plants[0].leaf_ids) {
      if (d0.truth.at(segment) >= 0) id_of_true_leaf[d0.truth.at(segment)] = leaf;
    }
    // An attempt with its reading, written at once.
    ProbeAttempt a;
    a.plant_id = 0;
    a.segment_id = static_cast<int>(plants[0].leaf_ids.begin()->first);
    a.leaf_id = plants[0].leaf_ids.begin()->second;
    a.outcome = ProbeOutcome::kProbed;
    a.target_m = plants[0].segmentation.segments.front().centroid;
    InstrumentReading r;
    r.instrument = "test_spectrometer";
    r.x = {700.0, 750.0};
    r.y = {0.1, 0.4};
    r.scalars.push_back({"chlorophyll_index", 1.7, "1"});
    a.reading = r;
    ASSERT_TRUE((*recorder)->record(a).ok());
    ASSERT_TRUE((*recorder)->finish("done", "{}").ok());
  }
  ASSERT_GE(id_of_true_leaf.size(), 4u);

  // The next day: grown, the pot turned and moved, the plant found at another index by the job's plant separation.
  auto recorder = StudyRecorder::open(path(), jobConfig("job-1", "2026-12-02T08:00:00.000Z"));
  ASSERT_TRUE(recorder.ok()) << recorder.error();
  d1.plant.box.id = 3;
  std::vector<PlantResult> plants{d1.plant};
  ASSERT_TRUE((*recorder)->identify(plants).ok());
  const PlantIdentity& who = (*recorder)->identities().at(0);
  EXPECT_FALSE(who.new_plant) << "the same pot, moved by a centimetre";
  EXPECT_GE(who.matched, 4u);
  size_t kept = 0, scored = 0;
  std::set<int64_t> ids;
  for (const auto& [segment, leaf] : plants[0].leaf_ids) {
    EXPECT_TRUE(ids.insert(leaf).second) << "two segments of one job share leaf id " << leaf;
    const int truth = d1.truth.at(segment);
    auto before = id_of_true_leaf.find(truth);
    if (truth < 0 || before == id_of_true_leaf.end() || d1.area_m2[truth] < kScoredLeafAreaM2) continue;
    ++scored;
    kept += leaf == before->second;
    EXPECT_EQ(leaf, before->second) << "true leaf " << truth << " changed its id";
  }
  EXPECT_GE(scored, 4u);
  EXPECT_EQ(kept, scored);
  ASSERT_TRUE((*recorder)->finish("done", "{}").ok());

  // The study holds both jobs, the reading, and each leaf's series.
  auto db = study::StudyDb::open(path(), "tracking", study::Mode::kRead);
  ASSERT_TRUE(db.ok()) << db.error();
  auto jobs = db->jobs();
  ASSERT_TRUE(jobs.ok());
  EXPECT_EQ(jobs->size(), 2u);
  auto series = db->series(id_of_true_leaf.begin()->second);
  ASSERT_TRUE(series.ok()) << series.error();
  EXPECT_EQ(series->size(), 2u) << "seen in both jobs";
  for (const study::SeriesEntry& e : *series) {
    ASSERT_TRUE(e.observation.has_value());
    EXPECT_NEAR(e.observation->normal.norm(), 1.0, 1e-6) << "each observation stores its leaf's normal";
    EXPECT_GT(e.observation->normal.z(), 0.0) << "oriented up, as the segmenter's normals";
  }
}

TEST_F(StudyRecorderTest, RevisitAsksForTheLeavesProbedLastTimeAtTheirSpot) {
  Day d0 = day(0), d1 = day(1);
  uint32_t probed_segment = 0;
  Eigen::Vector3d probed_at = Eigen::Vector3d::Zero(), probed_centroid = Eigen::Vector3d::Zero();
  int probed_truth = -1;
  int64_t probed_leaf = -1;
  {
    auto recorder = StudyRecorder::open(path(), jobConfig("job-0", "2026-12-01T08:00:00.000Z"));
    ASSERT_TRUE(recorder.ok()) << recorder.error();
    std::vector<PlantResult> plants{d0.plant};
    ASSERT_TRUE((*recorder)->identify(plants).ok());
    // Probe the largest true leaf at the middle of its segment.
    const LeafSegmentInfo* best = nullptr;
    for (const auto& s : plants[0].segmentation.segments) {
      if (d0.truth.at(s.id) >= 0 && (!best || s.area_m2 > best->area_m2)) best = &s;
    }
    ASSERT_NE(best, nullptr);
    probed_segment = best->id;
    probed_truth = d0.truth.at(best->id);
    probed_centroid = best->centroid;
    probed_leaf = plants[0].leaf_ids.at(probed_segment);
    probed_at =
        (*plants[0].segmentation.cloud)[best->indices[best->indices.size() / 2]].getVector3fMap().cast<double>();
    ProbeAttempt a;
    a.plant_id = 0;
    a.segment_id = static_cast<int>(probed_segment);
    a.leaf_id = plants[0].leaf_ids.at(probed_segment);
    a.outcome = ProbeOutcome::kProbed;
    a.target_m = probed_at;
    ASSERT_TRUE((*recorder)->record(a).ok());
    ASSERT_TRUE((*recorder)->finish("done", "{}").ok());
  }
  StudyRecorderConfig c = jobConfig("job-1", "2026-12-02T08:00:00.000Z");
  c.revisit = true;
  auto recorder = StudyRecorder::open(path(), c);
  ASSERT_TRUE(recorder.ok()) << recorder.error();
  // Before today's scan: the leaf probed last time, where it was then moved with the pot (for the lowered sweeps).
  auto to_reach = (*recorder)->leavesToReach(d1.plant.box);
  ASSERT_TRUE(to_reach.ok()) << to_reach.error();
  ASSERT_EQ(to_reach->size(), 1u);
  EXPECT_EQ(to_reach->front().leaf_id, probed_leaf);
  const auto footprint = [](const PlantBox& b) { return Eigen::Vector2d(0.5 * (b.min_m + b.max_m).head<2>()); };
  const Eigen::Vector2d moved = footprint(d1.plant.box) - footprint(d0.plant.box);
  EXPECT_LT((to_reach->front().centroid_m.head<2>() - (probed_centroid.head<2>() + moved)).norm(), 0.01);
  EXPECT_NEAR(to_reach->front().centroid_m.z(), probed_centroid.z(), 0.01);
  PlantBox elsewhere = d1.plant.box;  // a pot no job has seen
  elsewhere.min_m.x() += 1.0;
  elsewhere.max_m.x() += 1.0;
  auto none = (*recorder)->leavesToReach(elsewhere);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
  std::vector<PlantResult> plants{d1.plant};
  ASSERT_TRUE((*recorder)->identify(plants).ok());
  ASSERT_TRUE(plants[0].visit.has_value());
  ASSERT_EQ(plants[0].visit->size(), 1u) << "only the leaf probed last time";
  const auto& [segment, spot] = *plants[0].visit->begin();
  EXPECT_EQ(d1.truth.at(segment), probed_truth) << "the same true leaf";
  ASSERT_TRUE(spot.has_value());
  // The spot moved with the pot's turn: it lies on today's segment of that leaf, not where it was yesterday.
  const LeafSegmentation& seg = plants[0].segmentation;
  double nearest = 1e9;
  for (const auto& s : seg.segments) {
    if (s.id != segment) continue;
    for (int i : s.indices)
      nearest = std::min(nearest, ((*seg.cloud)[i].getVector3fMap().cast<double>() - *spot).norm());
  }
  EXPECT_LT(nearest, 0.01) << "the revisit spot is off today's leaf";
}

TEST_F(StudyRecorderTest, AStudyOfAnotherChamberIsRefused) {
  ASSERT_TRUE(StudyRecorder::open(path(), jobConfig("job-0", "2026-12-01T08:00:00.000Z")).ok());
  StudyRecorderConfig other = jobConfig("job-1", "2026-12-02T08:00:00.000Z");
  other.chamber = "another_chamber";
  auto refused = StudyRecorder::open(path(), other);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("another_chamber"), std::string::npos) << refused.error();
  EXPECT_NE(refused.error().find("tracking"), std::string::npos) << refused.error();
}

}  // namespace
}  // namespace leaf_probe
