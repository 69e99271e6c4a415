// The display data of a job (probing/job_markers.h) and the reading of a results folder (probing/results_folder.h):
// the shared palette, outcome colours as in scripts/report, marker counts per namespace, and a folder with a
// truncated CSV, a malformed row, a cut PCD and missing files (a warning each, the rest shown).
#include "leaf_probe/probing/job_markers.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "../support/synthetic_results_folder.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/probing/results_folder.h"

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;

double hueOf(const Rgba& c) {
  const double mx = std::max({c.r, c.g, c.b}), mn = std::min({c.r, c.g, c.b});
  if (mx - mn < 1e-9) return -1.0;
  double h = 0.0;
  if (mx == c.r) {
    h = std::fmod((c.g - c.b) / (mx - mn), 6.0);
  } else if (mx == c.g) {
    h = (c.b - c.r) / (mx - mn) + 2.0;
  } else {
    h = (c.r - c.g) / (mx - mn) + 4.0;
  }
  h /= 6.0;
  return h < 0.0 ? h + 1.0 : h;
}

double distance(const Rgba& a, const Rgba& b) {
  return std::sqrt((a.r - b.r) * (a.r - b.r) + (a.g - b.g) * (a.g - b.g) + (a.b - b.b) * (a.b - b.b));
}

TEST(Palette, ManyDistinctHuesNeverRed) {
  std::set<int> hue_bins;
  for (int i = 0; i < 40; ++i) {
    const Rgba c = distinctColour(i);
    const double h = hueOf(c);
    ASSERT_GE(h, 0.0) << "colour " << i << " is grey";
    EXPECT_GE(h, 0.06 - 1e-6) << "colour " << i << " is red";
    EXPECT_LE(h, 0.9 + 1e-6) << "colour " << i << " is red";
    if (i < 12) hue_bins.insert(static_cast<int>(h * 12.0));
    if (i > 0) {
      EXPECT_GT(distance(c, distinctColour(i - 1)), 0.25) << "colours " << i - 1 << " and " << i;
    }
  }
  // Today's old palette gave two alternating hues; 12 colours must spread over most of the hue circle.
  EXPECT_GE(hue_bins.size(), 7u);
  // Neighbours two apart (the old palette's failure) differ too.
  for (int i = 2; i < 40; ++i) EXPECT_GT(distance(distinctColour(i), distinctColour(i - 2)), 0.15) << i;
}

TEST(Palette, OutcomeColoursAreTheReportsOwn) {
  std::ifstream in(packageDir() + "/scripts/report");
  ASSERT_TRUE(in) << "scripts/report not found";
  std::stringstream text;
  text << in.rdbuf();
  const std::string report = text.str();
  int checked = 0;
  for (ProbeOutcome o : {ProbeOutcome::kProbed, ProbeOutcome::kUnreachable, ProbeOutcome::kNoPath,
                         ProbeOutcome::kExecutionFailed, ProbeOutcome::kSkipped}) {
    std::smatch m;
    const std::regex entry("\"" + std::string(toString(o)) + "\": \"#([0-9a-fA-F]{6})\"");
    ASSERT_TRUE(std::regex_search(report, m, entry)) << toString(o) << " not in OUTCOME_COLOURS";
    const unsigned rgb = static_cast<unsigned>(std::stoul(m[1], nullptr, 16));
    const Rgba c = outcomeColour(o);
    EXPECT_NEAR(c.r, ((rgb >> 16) & 0xff) / 255.0, 1e-6) << toString(o);
    EXPECT_NEAR(c.g, ((rgb >> 8) & 0xff) / 255.0, 1e-6) << toString(o);
    EXPECT_NEAR(c.b, (rgb & 0xff) / 255.0, 1e-6) << toString(o);
    ++checked;
  }
  EXPECT_EQ(checked, 5);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(report, m, std::regex("REJECTED_COLOUR = \"#([0-9a-fA-F]{6})\"")));
  EXPECT_NEAR(rejectedColour().r, ((std::stoul(m[1], nullptr, 16) >> 16) & 0xff) / 255.0, 1e-6);
}

std::map<std::string, std::vector<const MarkerData*>> byNamespace(const std::vector<MarkerData>& markers) {
  std::map<std::string, std::vector<const MarkerData*>> out;
  for (const MarkerData& m : markers) out[m.ns].push_back(&m);
  return out;
}

TEST(JobMarkers, OneNamespacePerKindAndTheLatestRowWins) {
  JobMarkerConfig config;
  config.tip_in_flange_m = {0.0866, 0.0268, 0.2485};
  JobMarkers markers(config);
  PlantBox a, b;
  a.id = 0;
  a.min_m = {0.7, -0.6, -0.3};
  a.max_m = {1.0, -0.3, -0.1};
  b.id = 1;
  b.min_m = {0.7, 0.1, -0.3};
  b.max_m = {1.0, 0.4, -0.1};
  markers.setPlants({a, b});
  std::vector<Eigen::Vector3f> points;
  std::vector<int> labels;
  for (int i = 0; i < 30; ++i) {
    points.emplace_back(0.8f, -0.5f + 0.001f * i, -0.2f);
    labels.push_back(i < 5 ? -1 : (i % 3) + 10);  // ids 10, 11, 12 and rejected points
  }
  std::vector<ProbeTarget> candidates(4);
  for (size_t i = 0; i < candidates.size(); ++i) candidates[i].position = {0.8, -0.5 + 0.01 * i, -0.2};
  markers.setSegmentation(0, points, labels, candidates);

  ProbeAttempt probed;
  probed.plant_id = 0;
  probed.segment_id = 10;
  probed.candidate_id = 0;
  probed.target_m = candidates[0].position;
  probed.outcome = ProbeOutcome::kNoPath;
  markers.addAttempt(probed);
  probed.outcome = ProbeOutcome::kProbed;  // pass 2 of the same candidate
  probed.joint_goal = test::syntheticGoal(0.0);
  AttemptMotion motion;
  motion.q_approach = test::syntheticGoal(0.2);
  motion.path = {test::syntheticGoal(-0.5), *motion.q_approach, *probed.joint_goal};
  markers.addAttempt(probed, motion);
  ProbeAttempt skipped = probed;
  skipped.candidate_id = 1;
  skipped.joint_goal.reset();
  skipped.outcome = ProbeOutcome::kSkipped;
  markers.addAttempt(skipped);
  ProbeAttempt unreachable = skipped;
  unreachable.candidate_id = 2;
  unreachable.outcome = ProbeOutcome::kUnreachable;
  markers.addAttempt(unreachable);
  markers.setCurrentPath({test::syntheticGoal(0.0), test::syntheticGoal(1.0)});

  const std::vector<MarkerData> all = markers.markers();
  auto ns = byNamespace(all);
  EXPECT_EQ(ns[job_markers::kPlantBoxes].size(), 2u);
  EXPECT_EQ(ns[job_markers::kPlantLabels].size(), 2u);
  ASSERT_EQ(ns[job_markers::kSegments].size(), 1u);
  ASSERT_EQ(ns[job_markers::kCandidates].size(), 1u);
  EXPECT_EQ(ns[job_markers::kCandidates][0]->points.size(), 4u);
  ASSERT_EQ(ns[job_markers::kCandidateNormals].size(), 1u);
  EXPECT_EQ(ns[job_markers::kCandidateNormals][0]->points.size(), 8u);
  for (const char* name : job_markers::kNamespaces) EXPECT_TRUE(ns.count(name)) << name;
  for (const MarkerData& m : all) {
    bool known = false;
    for (const char* name : job_markers::kNamespaces) known = known || m.ns == name;
    EXPECT_TRUE(known) << m.ns;
  }

  // Segments: rejected red, each id one colour, three ids three colours.
  const MarkerData& seg = *ns[job_markers::kSegments][0];
  ASSERT_EQ(seg.colours.size(), points.size());
  std::map<int, std::vector<Rgba>> colour_of;
  for (size_t i = 0; i < labels.size(); ++i) colour_of[labels[i]].push_back(seg.colours[i]);
  EXPECT_LT(distance(colour_of[-1].front(), rejectedColour()), 1e-6);
  for (auto& [id, colours] : colour_of) {
    for (const Rgba& c : colours) EXPECT_LT(distance(c, colours.front()), 1e-6) << "segment " << id;
  }
  EXPECT_GT(distance(colour_of[10].front(), colour_of[11].front()), 0.25);
  EXPECT_GT(distance(colour_of[11].front(), colour_of[12].front()), 0.25);
  EXPECT_GT(distance(colour_of[10].front(), colour_of[12].front()), 0.15);

  // Outcomes: one sphere list per outcome, the first no_path row replaced by the probed one.
  std::map<ProbeOutcome, const MarkerData*> outcome;
  for (const MarkerData* m : ns[job_markers::kOutcomes]) outcome[static_cast<ProbeOutcome>(m->id)] = m;
  ASSERT_EQ(outcome.size(), 3u);
  EXPECT_FALSE(outcome.count(ProbeOutcome::kNoPath));
  for (const auto& [o, m] : outcome) {
    EXPECT_EQ(m->points.size(), 1u) << toString(o);
    EXPECT_LT(distance(m->colour, outcomeColour(o)), 1e-6) << toString(o);
  }
  // rviz ignores text on any type but text, with a Warn on the display ("Non-empty text is ignored").
  for (const MarkerData& m : all) {
    if (m.type != MarkerData::Type::kText) {
      EXPECT_TRUE(m.text.empty()) << m.ns << "/" << m.id << ": " << m.text;
    }
  }
  // Segment ids as the files number them, one label per segment of plant 0 (ids 10, 11, 12).
  std::set<std::string> seg_labels;
  for (const MarkerData* m : ns[job_markers::kSegmentLabels]) {
    EXPECT_EQ(m->type, MarkerData::Type::kText);
    seg_labels.insert(m->text);
  }
  EXPECT_EQ(seg_labels, (std::set<std::string>{"seg 10", "seg 11", "seg 12"}));
  // The legend: every outcome's name, and a sphere in each outcome's colour.
  std::set<std::string> legend;
  const MarkerData* legend_spheres = nullptr;
  for (const MarkerData* m : ns[job_markers::kOutcomeLegend]) {
    if (m->type == MarkerData::Type::kText) legend.insert(m->text);
    if (m->type == MarkerData::Type::kSphereList) legend_spheres = m;
  }
  EXPECT_EQ(legend, (std::set<std::string>{"probed", "skipped", "unreachable", "no_path", "execution_failed",
                                           "instrument_failed"}));
  ASSERT_NE(legend_spheres, nullptr);
  ASSERT_EQ(legend_spheres->colours.size(), 6u);
  EXPECT_LT(distance(legend_spheres->colours[0], outcomeColour(ProbeOutcome::kProbed)), 1e-6);
  // Probing pose: flange to tip at the joint goal; approach from the approach pose's tip (not skipped rows).
  UrKinematics kinematics;
  ASSERT_EQ(ns[job_markers::kProbePoses].size(), 1u);
  const MarkerData& pose = *ns[job_markers::kProbePoses][0];
  ASSERT_EQ(pose.points.size(), 2u);
  const Isometry T = kinematics.forward(*probed.joint_goal);
  EXPECT_LT((pose.points[0] - T.translation()).norm(), 1e-9);
  EXPECT_LT((pose.points[1] - T * config.tip_in_flange_m).norm(), 1e-9);
  const MarkerData& approach = *ns[job_markers::kApproaches][0];
  ASSERT_EQ(approach.points.size(), 4u) << "probed and unreachable, not skipped";
  EXPECT_LT((approach.points[0] - kinematics.forward(*motion.q_approach) * config.tip_in_flange_m).norm(), 1e-9);
  EXPECT_LT(distance(approach.colours[0], outcomeColour(ProbeOutcome::kProbed)), 1e-6);
  // Paths: tip samples from the first to the last configuration.
  const MarkerData& path = *ns[job_markers::kProbePath][0];
  EXPECT_EQ(path.points.size(), 2u * config.path_samples_per_segment + 1);
  EXPECT_LT((path.points.back() - T * config.tip_in_flange_m).norm(), 1e-9);
  EXPECT_EQ(ns[job_markers::kCurrentPath][0]->points.size(), config.path_samples_per_segment + 1u);

  markers.clear();
  EXPECT_TRUE(markers.markers().empty());
}

TEST(JobMarkers, MismatchedLabelsDrawNoPointsButKeepCandidates) {
  JobMarkers markers;
  std::vector<ProbeTarget> candidates(2);
  markers.setSegmentation(3, {Eigen::Vector3f::Zero(), Eigen::Vector3f::Ones()}, {0}, candidates);
  auto ns = byNamespace(markers.markers());
  EXPECT_EQ(ns.count(job_markers::kSegments), 0u);
  EXPECT_EQ(ns[job_markers::kCandidates].size(), 1u);
}

class ResultsFolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("job_markers_test_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    ASSERT_TRUE(test::writeSyntheticResults(dir_.string()).ok());
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(ResultsFolderTest, ReadsEverythingTheJobWrote) {
  auto folder = readResultsFolder(dir_.string());
  ASSERT_TRUE(folder.ok()) << folder.error();
  EXPECT_TRUE(folder->warnings.empty()) << folder->warnings.front();
  EXPECT_EQ(folder->chamber_map.size(), static_cast<size_t>(test::SyntheticResults::kMapPoints));
  ASSERT_EQ(folder->plants.size(), 2u);
  EXPECT_EQ(folder->plants.at(0).scan.size(), 40u);
  EXPECT_EQ(folder->plants.at(1).scan.size(), 20u);
  EXPECT_EQ(folder->plants.at(0).points.size(), 35u);
  ASSERT_EQ(folder->plants.at(0).labels.size(), 35u);
  EXPECT_EQ(std::count(folder->plants.at(0).labels.begin(), folder->plants.at(0).labels.end(), -1), 5);
  EXPECT_EQ(folder->plants.at(0).candidates.size(), 6u);
  EXPECT_EQ(folder->plants.at(1).candidates.size(), 2u);
  EXPECT_NEAR(folder->plants.at(0).candidates[1].normal.y(), Eigen::Vector3d(0, 0.1, 1).normalized().y(), 1e-6);
  ASSERT_EQ(folder->attempts.size(), 5u);
  EXPECT_EQ(folder->attempts[3].outcome, ProbeOutcome::kNoPath);
  const auto boxes = folder->plantBoxes();
  ASSERT_EQ(boxes.size(), 2u);
  EXPECT_NEAR((boxes[0].min_m - Eigen::Vector3d(0.70, -0.60, -0.30)).norm(), 0.0, 1e-6);
  EXPECT_NEAR((boxes[1].max_m - Eigen::Vector3d(1.00, 0.40, -0.05)).norm(), 0.0, 1e-6);
}

TEST_F(ResultsFolderTest, BadFilesAreAWarningEachAndTheRestIsShown) {
  // probe_attempts.csv: row 2 (line 3) malformed, the last row cut short mid-way.
  std::vector<std::string> lines;
  {
    std::ifstream in(file("probe_attempts.csv"));
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_EQ(lines.size(), 6u);
  lines[2].replace(0, lines[2].find(','), "zero");
  {
    std::ofstream out(file("probe_attempts.csv"), std::ios::trunc);
    for (size_t i = 0; i < lines.size(); ++i) out << (i + 1 < lines.size() ? lines[i] + "\n" : lines[i].substr(0, 40));
  }
  // plant 1's labelled cloud cut in its binary data; candidates.csv missing.
  const auto size = fs::file_size(file("plant_1_segments.pcd"));
  fs::resize_file(file("plant_1_segments.pcd"), size - 50);
  fs::remove(file("candidates.csv"));
  fs::remove(file("plant_0_segments.pcd"));  // plant 0 keeps its scan: its box, no segments

  auto folder = readResultsFolder(dir_.string());
  ASSERT_TRUE(folder.ok()) << folder.error();
  std::string all;
  for (const std::string& w : folder->warnings) all += w + "\n";
  ASSERT_EQ(folder->warnings.size(), 5u) << all;
  EXPECT_NE(all.find("plant_0_segments.pcd: missing"), std::string::npos) << all;
  EXPECT_NE(all.find("probe_attempts.csv:3:"), std::string::npos) << all;
  EXPECT_NE(all.find("probe_attempts.csv:6: row cut short"), std::string::npos) << all;
  EXPECT_NE(all.find("plant_1_segments.pcd"), std::string::npos) << all;
  EXPECT_NE(all.find("candidates.csv: missing"), std::string::npos) << all;
  // The other rows and both scans (so both boxes) are there.
  ASSERT_EQ(folder->attempts.size(), 3u);
  EXPECT_EQ(folder->attempts[0].outcome, ProbeOutcome::kProbed);
  EXPECT_EQ(folder->attempts[1].outcome, ProbeOutcome::kSkipped);
  EXPECT_EQ(folder->attempts[2].outcome, ProbeOutcome::kNoPath);
  EXPECT_TRUE(folder->plants.at(0).points.empty());
  EXPECT_TRUE(folder->plants.at(1).points.empty());
  EXPECT_EQ(folder->plants.at(0).scan.size(), 40u);
  EXPECT_EQ(folder->plantBoxes().size(), 2u);
  JobMarkers markers;
  for (const ProbeAttempt& a : folder->attempts) markers.addAttempt(a);
  EXPECT_EQ(byNamespace(markers.markers())[job_markers::kOutcomes].size(), 3u);
}

TEST_F(ResultsFolderTest, AnotherFileUnderTheAttemptsNameIsOneWarningAndNoRows) {
  {
    std::ofstream out(file("probe_attempts.csv"), std::ios::trunc);
    out << "time,temperature_c\n2026-12-24T10:00:00Z,21.5\n";
  }
  auto folder = readResultsFolder(dir_.string());
  ASSERT_TRUE(folder.ok()) << folder.error();
  ASSERT_EQ(folder->warnings.size(), 1u);
  EXPECT_EQ(folder->warnings[0],
            file("probe_attempts.csv") + ": not a probe attempts file (header differs) (no attempts shown)");
  EXPECT_TRUE(folder->attempts.empty());
  EXPECT_EQ(folder->plants.size(), 2u);
}

TEST_F(ResultsFolderTest, AFolderWithNothingGivesWarningsNotAFailure) {
  for (const auto& entry : fs::directory_iterator(dir_)) fs::remove(entry.path());
  auto folder = readResultsFolder(dir_.string());
  ASSERT_TRUE(folder.ok()) << folder.error();
  EXPECT_TRUE(folder->plants.empty());
  EXPECT_TRUE(folder->attempts.empty());
  EXPECT_EQ(folder->warnings.size(), 4u) << "map, plants, candidates, attempts";
  EXPECT_FALSE(readResultsFolder((dir_ / "does_not_exist").string()).ok());
}

}  // namespace
}  // namespace leaf_probe
