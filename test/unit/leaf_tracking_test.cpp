// Leaf tracking across days on grown simulated plants unlike the shipped scenes (other species parameters, leaf
// counts, sizes, droop; pots turned and moved between days by the world's day draw): every true leaf over 10 cm^2
// segmented on both days is matched to itself, no pair is wrong, new leaves are new and a cut leaf is missing.
// Also: the assignment against brute force, registration against a known turn and shift, and bad input.
#include "leaf_probe/perception/leaf_tracking.h"

#include <gtest/gtest.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include "../support/grown_plant_scan.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/sim/scene.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {
namespace {

using test::DayScan;
using test::kPotLabel;
using test::kStemLabel;
using test::onePotScene;
using test::scanDay;

constexpr double kMinScoredLeafAreaM2 = 10e-4;  // 10 cm^2
LeafSegmenterConfig segmenterConfig() {
  const std::string path = packageDir() + "/config/perception.yaml";
  auto yaml = loadYamlFile(path);
  EXPECT_TRUE(yaml.ok());
  auto config = loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], path);
  EXPECT_TRUE(config.ok()) << config.error();
  config->auto_resolution = true;                // 0.3 mm noise: as segment_leaves --auto
  config->rg_max_cluster_points_at_1mm = 40000;  // long blades exceed Table 2's 1 dm^2 (species tuning)
  return *config;
}

/// The true label under a point (its nearest sample).
class PointLabels {
 public:
  explicit PointLabels(const DayScan& scan) : labels_(scan.labels) {
    for (const auto& p : scan.points) cloud_->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    tree_.setInputCloud(cloud_);
  }
  int at(const Eigen::Vector3d& p) const {
    pcl::Indices nearest(1);
    std::vector<float> sqr(1);
    tree_.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, nearest, sqr);
    return labels_[nearest[0]];
  }

 private:
  std::vector<int> labels_;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud_{new pcl::PointCloud<pcl::PointXYZ>};
  pcl::KdTreeFLANN<pcl::PointXYZ> tree_;
};

struct SegmentedDay {
  LeafSegmentation segmentation;
  PlantLeaves leaves;
  std::map<uint32_t, int> truth;  // segment id -> majority true label
  std::map<uint32_t, std::string> mix;
  std::map<uint32_t, std::set<int>> shares;  // the leaves holding >= 20 % of the segment
};

SegmentedDay segmentDay(const DayScan& scan, bool anchored) {
  SegmentedDay out;
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (const auto& p : scan.points) cloud.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  auto result = LeafSegmenter(segmenterConfig()).segment(cloud);
  EXPECT_TRUE(result.ok()) << result.error();
  out.segmentation = std::move(*result);
  PotAnchor pot;
  pot.centre_m = scan.pot_centre;
  out.leaves = plantLeavesFromSegmentation(out.segmentation, anchored ? std::optional<PotAnchor>(pot) : std::nullopt);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud.makeShared());
  for (const auto& s : out.segmentation.segments) {
    std::map<int, int> votes;
    for (int i : s.indices) {
      pcl::Indices nearest(1);
      std::vector<float> sqr(1);
      tree.nearestKSearch((*out.segmentation.cloud)[i], 1, nearest, sqr);
      ++votes[scan.labels[nearest[0]]];
    }
    out.truth[s.id] =
        std::max_element(votes.begin(), votes.end(), [](auto& a, auto& b) { return a.second < b.second; })->first;
    constexpr double kShare = 0.2;
    for (const auto& [label, n] : votes) {
      if (label >= 0 && n >= kShare * s.indices.size()) out.shares[s.id].insert(label);
    }
    out.shares[s.id];
    std::string mix;
    for (const auto& [label, n] : votes) mix += " " + std::to_string(label) + ":" + std::to_string(n);
    out.mix[s.id] = mix;
  }
  return out;
}

struct Tally {
  int plants = 0, scored = 0, matched_self = 0, wrong = 0, true_new = 0, reported_new = 0, cut = 0, cut_missing = 0,
      phantom_new = 0, majority_differs = 0, spot_on_sibling = 0;
  std::vector<double> ms;
};

/// Day `day` vs `day + 1` of the plant under a world that turns and moves pots; optionally a leaf cut on day + 1.
struct View {
  bool pot_points = true;  // the scan shows the pot's rim and soil
  bool anchored = true;    // the pot centre is given
  /// The day after, the grown leaves hide the rim and soil (the lowest points of the two days are then centimetres
  /// apart in height).
  bool pot_hidden_after = false;
};

void trackPlant(const PlantSpec& plant, int day, unsigned world_seed, int cut_leaf, View view, Tally& tally) {
  WorldConfig world;
  world.seed = world_seed;
  world.pot_turn_deg = 30.0;
  world.pot_shift_m = 0.01;
  const SceneConfig scene = onePotScene(plant);
  world.day = day;
  const SceneConfig scene_before = sceneOnDay(scene, world);
  world.day = day + 1;
  const SceneConfig scene_after = sceneOnDay(scene, world);
  const DayScan before = scanDay(scene_before, 1000 + world_seed, -1, view.pot_points);
  const DayScan after = scanDay(scene_after, 2000 + world_seed, cut_leaf, view.pot_points && !view.pot_hidden_after);
  const SegmentedDay sb = segmentDay(before, view.anchored), sa = segmentDay(after, view.anchored);
  auto matching = matchLeaves(sb.leaves, sa.leaves, LeafTrackingConfig());
  ASSERT_TRUE(matching.ok()) << matching.error();
  EXPECT_TRUE(matching->registration.accepted) << matching->registration.refusal;
  ++tally.plants;
  tally.ms.push_back(matching->timings.total_ms);
  const PotMove move = potMoveOnDay(world, day + 1, 0);
  const PotMove previous = potMoveOnDay(world, day, 0);
  std::printf(
      "%s seed %u day %d->%d (%s): pot turned %.1f deg (registered %.1f), %zu / %zu segments, %zu pairs, %zu new, %zu "
      "missing, fit %.2f mm, inliers %.0f %%, %.0f ms (registration %.0f)\n",
      plant.species.c_str(), plant.seed, day, day + 1,
      view.anchored           ? "pot anchor"
      : view.pot_hidden_after ? "pot scanned before only"
      : view.pot_points       ? "pot scanned, no anchor"
                              : "plant only",
      move.turn_deg - previous.turn_deg, -matching->registration.turn_deg, sb.leaves.segments.size(),
      sa.leaves.segments.size(), matching->pairs.size(), matching->new_ids.size(), matching->missing_ids.size(),
      matching->registration.fitness_rms_m * 1e3, matching->registration.inlier_fraction * 100.0,
      matching->timings.total_ms, matching->timings.registration_ms);
  // Which true leaves each day's segments show.
  std::map<int, std::vector<uint32_t>> seen_before, seen_after;
  for (const auto& [id, t] : sb.truth) {
    if (t >= 0) seen_before[t].push_back(id);
  }
  for (const auto& [id, t] : sa.truth) {
    if (t >= 0) seen_after[t].push_back(id);
  }
  // A pair is wrong when its two points (what track_leaves writes) lie on different true leaves. A segment that
  // holds several leaves (a trifoliate's leaflets) can change its majority leaf between days; counted apart.
  const PointLabels labels_before(before), labels_after(after);
  std::set<int> matched_leaves;
  for (const LeafPair& pair : matching->pairs) {
    const int tb = sb.truth.at(pair.before_id), ta = sa.truth.at(pair.after_id);
    const int pb = labels_before.at(pair.before_point), pa = labels_after.at(pair.after_point);
    if (tb == ta) matched_leaves.insert(tb);
    if (tb != ta) ++tally.majority_differs;
    // Wrong: the two segments share no leaf (>= 20 % of either). Both points on leaves of one shared segment but
    // on different ones (a merged trifoliate's leaflets) is a spot error, counted apart.
    const bool share = sb.shares.at(pair.before_id).count(ta) || sa.shares.at(pair.after_id).count(tb) ||
                       sb.shares.at(pair.before_id).count(pa) || sa.shares.at(pair.after_id).count(pb);
    if (pb != pa && share) ++tally.spot_on_sibling;
    if (pb != pa && !share) {
      ++tally.wrong;
      std::printf(
          "  WRONG: before segment %u (leaf %d) -> after segment %u (leaf %d), cost %.2f overlap %.2f centroid %.1f mm "
          "normal %.1f deg area x%.2f base %.1f mm\n",
          pair.before_id, tb, pair.after_id, ta, pair.cost, pair.overlap, pair.centroid_distance_m * 1e3,
          pair.normal_angle_deg, pair.area_ratio, pair.base_distance_m * 1e3);
      std::printf("    points on leaves %d and %d\n", pb, pa);
      for (const auto& [id, t] : sb.truth)
        std::printf("    before segment %u: leaf %d (%s)\n", id, t, sb.mix.at(id).c_str());
      for (const auto& [id, t] : sa.truth)
        std::printf("    after segment %u: leaf %d (%s)\n", id, t, sa.mix.at(id).c_str());
    }
  }
  for (const auto& [leaf, ids] : seen_before) {
    if (!seen_after.count(leaf)) continue;
    if (before.leaf_area_m2.at(leaf) <= kMinScoredLeafAreaM2 || after.leaf_area_m2.at(leaf) <= kMinScoredLeafAreaM2)
      continue;
    ++tally.scored;
    if (matched_leaves.count(leaf)) {
      ++tally.matched_self;
    } else {
      std::printf("  leaf %d (%.0f -> %.0f cm^2) not matched to itself\n", leaf, before.leaf_area_m2.at(leaf) * 1e4,
                  after.leaf_area_m2.at(leaf) * 1e4);
      for (const auto& p : matching->pairs) {
        if (sb.truth.at(p.before_id) == leaf || sa.truth.at(p.after_id) == leaf) {
          std::printf(
              "    pair %u-%u cost %.2f overlap %.2f centroid %.1f mm normal %.1f deg area x%.2f base %.1f mm\n",
              p.before_id, p.after_id, p.cost, p.overlap, p.centroid_distance_m * 1e3, p.normal_angle_deg, p.area_ratio,
              p.base_distance_m * 1e3);
        }
      }
    }
  }
  const std::set<uint32_t> new_ids(matching->new_ids.begin(), matching->new_ids.end());
  const std::set<uint32_t> missing_ids(matching->missing_ids.begin(), matching->missing_ids.end());
  for (const auto& [leaf, ids] : seen_after) {
    if (seen_before.count(leaf) || before.leaf_area_m2.count(leaf)) continue;  // not new
    ++tally.true_new;
    bool reported = false;
    for (uint32_t id : ids) reported |= new_ids.count(id) > 0;
    tally.reported_new += reported;
  }
  for (uint32_t id : matching->new_ids) {
    const int t = sa.truth.at(id);
    if (t >= 0 && seen_before.count(t)) ++tally.phantom_new;  // a piece of a known leaf taken for a new one
  }
  if (cut_leaf >= 0 && seen_before.count(cut_leaf)) {
    ++tally.cut;
    bool all_missing = true;
    for (uint32_t id : seen_before.at(cut_leaf)) all_missing &= missing_ids.count(id) > 0;
    tally.cut_missing += all_missing;
  }
}

/// A test plant: its species, seed and leaf count (the rest as PlantSpec's defaults).
PlantSpec plantSpec(const std::string& species, unsigned seed, int leaf_count) {
  PlantSpec p;
  p.species = species;
  p.seed = seed;
  p.leaf_count = leaf_count;
  return p;
}

/// Plants unlike the shipped scenes: other seeds, leaf counts, sizes, droop, ages.
std::vector<std::pair<PlantSpec, int>> testPlants() {
  std::vector<std::pair<PlantSpec, int>> plants;  // spec, cut leaf
  PlantSpec a = plantSpec("artificial", 101, 8);
  a.leaf_length_scale = 1.3;
  a.leaf_width_scale = 1.6;
  a.droop_scale = 0.6;
  a.age_days = referenceAgeDays("artificial") - 2.0;
  plants.push_back({a, 2});
  PlantSpec s = plantSpec("soybean", 102, 3);
  s.leaf_length_scale = 1.25;
  s.leaf_width_scale = 1.2;
  s.age_days = referenceAgeDays("soybean") - 1.0;
  plants.push_back({s, 1});
  PlantSpec m = plantSpec("maize", 103, 5);
  m.leaf_length_scale = 0.8;
  m.leaf_width_scale = 1.3;
  m.droop_scale = 1.3;
  plants.push_back({m, 0});
  PlantSpec d = plantSpec("artificial", 104, 10);
  d.leaf_length_scale = 1.1;
  d.leaf_width_scale = 1.4;
  d.droop_scale = 1.5;
  d.age_days = referenceAgeDays("artificial") + 2.0;
  plants.push_back({d, 4});
  return plants;
}

TEST(LeafTrackingTest, GrownPlantsKeepTheirLeaves) {
  Tally tally;
  unsigned world_seed = 1;
  for (const auto& [plant, cut] : testPlants()) {
    // Day 0 -> 1 with the pot scanned and its centre given, 2 -> 3 with the pot scanned only and a leaf cut,
    // 4 -> 5 with the plant alone (cropped above the pot), 6 -> 7 with the pot seen on the first day only.
    trackPlant(plant, 0, world_seed++, -1, {true, true}, tally);
    trackPlant(plant, 2, world_seed++, cut, {true, false}, tally);
    trackPlant(plant, 4, world_seed++, -1, {false, false}, tally);
    trackPlant(plant, 6, world_seed++, -1, {true, false, true}, tally);
  }
  std::vector<double> ms = tally.ms;
  std::sort(ms.begin(), ms.end());
  std::printf(
      "%d plants: %d of %d leaves > 10 cm^2 seen on both days matched to themselves, %d wrong pairs; new leaves "
      "reported new %d of %d; cut leaves missing %d of %d; pieces of known leaves taken for new %d; pairs whose "
      "segments' majority leaf differs %d, whose two points lie on different leaves of one shared segment %d; matching "
      "%.0f ms median, %.0f ms max per plant\n",
      tally.plants, tally.matched_self, tally.scored, tally.wrong, tally.reported_new, tally.true_new,
      tally.cut_missing, tally.cut, tally.phantom_new, tally.majority_differs, tally.spot_on_sibling, ms[ms.size() / 2],
      ms.back());
  EXPECT_EQ(tally.wrong, 0);
  EXPECT_EQ(tally.matched_self, tally.scored);
  EXPECT_GT(tally.scored, 20);
  EXPECT_EQ(tally.reported_new, tally.true_new);
  EXPECT_EQ(tally.cut_missing, tally.cut);
  EXPECT_GT(tally.cut, 0);
}

double bruteForce(const Eigen::MatrixXd& c, double forbidden, std::vector<int>* best_assignment) {
  // Rows <= cols: every row takes a distinct column or none (none costs nothing but is never better than a real
  // allowed entry here: the test matrices are positive, so compare on the assignment count first).
  const int n = static_cast<int>(c.rows()), m = static_cast<int>(c.cols());
  std::vector<int> cols(m);
  std::iota(cols.begin(), cols.end(), 0);
  double best = 1e18;
  int best_count = -1;
  do {
    double sum = 0.0;
    int count = 0;
    std::vector<int> a(n, -1);
    for (int i = 0; i < n; ++i) {
      if (c(i, cols[i]) >= forbidden) continue;
      sum += c(i, cols[i]);
      a[i] = cols[i];
      ++count;
    }
    if (count > best_count || (count == best_count && sum < best - 1e-12)) {
      best = sum;
      best_count = count;
      *best_assignment = a;
    }
  } while (std::next_permutation(cols.begin(), cols.end()));
  return best;
}

TEST(LeafTrackingTest, AssignmentIsOptimal) {
  Eigen::MatrixXd known(3, 3);
  known << 4, 1, 3, 2, 0, 5, 3, 2, 2;
  EXPECT_EQ(solveAssignment(known), (std::vector<int>{1, 0, 2}));  // 1 + 2 + 2 = 5
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double forbidden = 1e9;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 1 + trial % 5, m = n + trial % 3;
    Eigen::MatrixXd c(n, m);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < m; ++j) c(i, j) = unit(rng) < 0.2 ? forbidden : unit(rng) * 10.0;
    }
    std::vector<int> expected;
    const double best = bruteForce(c, forbidden, &expected);
    const std::vector<int> got = solveAssignment(c, forbidden);
    double sum = 0.0;
    int count = 0, expected_count = 0;
    std::set<int> used;
    for (int i = 0; i < n; ++i) {
      if (got[i] < 0) continue;
      ASSERT_LT(c(i, got[i]), forbidden) << "a forbidden entry was chosen";
      EXPECT_TRUE(used.insert(got[i]).second) << "a column twice";
      sum += c(i, got[i]);
      ++count;
    }
    for (int e : expected) expected_count += e >= 0;
    EXPECT_EQ(count, expected_count) << "trial " << trial;
    EXPECT_NEAR(sum, best, 1e-9) << "trial " << trial;
    // The transposed problem (more rows than columns) has the same optimum.
    const std::vector<int> got_t = solveAssignment(c.transpose(), forbidden);
    double sum_t = 0.0;
    for (int j = 0; j < m; ++j) sum_t += got_t[j] >= 0 ? c(got_t[j], j) : 0.0;
    EXPECT_NEAR(sum_t, best, 1e-9) << "trial " << trial;
  }
}

TEST(LeafTrackingTest, RegistrationRecoversAKnownTurnAndShift) {
  PlantSpec plant = plantSpec("maize", 7, 6);
  const DayScan scan = scanDay(onePotScene(plant), 3);
  const Eigen::Vector3d axis_point = scan.pot_centre;
  for (double turn_deg : {-28.0, 12.0, 35.0}) {
    Eigen::Isometry3d T_after_before = Eigen::Isometry3d::Identity();  // the pot moved: before -> after
    T_after_before.translate(axis_point + Eigen::Vector3d(0.008, -0.006, 0.001));
    T_after_before.rotate(Eigen::AngleAxisd(turn_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()));
    T_after_before.translate(-axis_point);
    PlantLeaves before, after;
    before.points = scan.points;
    for (const auto& p : scan.points) after.points.push_back((T_after_before * p.cast<double>()).cast<float>());
    auto reg = registerPlant(before, after, LeafTrackingConfig());
    ASSERT_TRUE(reg.ok()) << reg.error();
    const Eigen::Isometry3d error = reg->T_before_after * T_after_before;  // identity when exact
    double worst_m = 0.0;
    for (const auto& p : scan.points) worst_m = std::max(worst_m, (error * p.cast<double>() - p.cast<double>()).norm());
    std::printf("turn %.0f deg: registered %.2f deg, worst point error %.2f mm, fit %.2f mm\n", turn_deg,
                -reg->turn_deg, worst_m * 1e3, reg->fitness_rms_m * 1e3);
    EXPECT_NEAR(-reg->turn_deg, turn_deg, 0.3);
    EXPECT_LT(worst_m, 0.002);
  }
}

TEST(LeafTrackingTest, RegistrationDoesNotDependOnTheThreads) {
  // The coarse search's turns are spread over threads; the registration must be the same with one thread or more.
  PlantSpec plant = plantSpec("artificial", 21, 8);
  WorldConfig world;
  world.day = 1;
  world.pot_turn_deg = 25.0;
  world.pot_shift_m = 0.01;
  PlantLeaves before, after;
  before.points = scanDay(sceneOnDay(onePotScene(plant), world), 1).points;
  world.day = 2;
  after.points = scanDay(sceneOnDay(onePotScene(plant), world), 2).points;
  ASSERT_GT(before.points.size(), 1000u);
  ASSERT_GT(after.points.size(), 1000u);
  LeafTrackingConfig one;
  one.threads = 1;
  LeafTrackingConfig three;
  three.threads = 3;
  auto a = registerPlant(before, after, one);
  auto b = registerPlant(before, after, three);
  ASSERT_TRUE(a.ok()) << a.error();
  ASSERT_TRUE(b.ok()) << b.error();
  EXPECT_TRUE(a->T_before_after.matrix() == b->T_before_after.matrix()) << a->T_before_after.matrix() << "\nvs\n"
                                                                        << b->T_before_after.matrix();
  EXPECT_EQ(a->iterations, b->iterations);
  EXPECT_EQ(a->fitness_rms_m, b->fitness_rms_m);
}

TEST(LeafTrackingTest, AnotherPlantIsRefusedNotMatched) {
  // Yesterday's scan of one plant against today's of another (a pot swapped, or a wrong plant association): no turn
  // fits, and no leaf may be filed under a leaf of the other plant.
  PlantSpec maize = plantSpec("maize", 31, 6);
  PlantSpec broad = plantSpec("artificial", 32, 9);
  broad.leaf_width_scale = 1.5;
  const SegmentedDay before = segmentDay(scanDay(onePotScene(maize), 5), false);
  const SegmentedDay after = segmentDay(scanDay(onePotScene(broad), 6), false);
  ASSERT_FALSE(before.leaves.segments.empty());
  ASSERT_FALSE(after.leaves.segments.empty());
  auto matching = matchLeaves(before.leaves, after.leaves, LeafTrackingConfig());
  ASSERT_TRUE(matching.ok()) << matching.error();
  std::printf("another plant: fit %.2f mm, inliers %.0f %%: %s\n", matching->registration.fitness_rms_m * 1e3,
              matching->registration.inlier_fraction * 100.0, matching->registration.refusal.c_str());
  EXPECT_FALSE(matching->registration.accepted);
  EXPECT_NE(matching->registration.refusal.find("registration refused"), std::string::npos);
  EXPECT_TRUE(matching->pairs.empty());
  EXPECT_EQ(matching->new_ids.size(), after.leaves.segments.size());
  EXPECT_EQ(matching->missing_ids.size(), before.leaves.segments.size());
}

TEST(LeafTrackingTest, BadInputIsAClearError) {
  PlantLeaves empty, plant, millimetres, leafless;
  plant.points = {Eigen::Vector3f(0.1f, 0.0f, 0.0f), Eigen::Vector3f(0.1f, 0.01f, 0.0f),
                  Eigen::Vector3f(0.11f, 0.0f, 0.0f)};
  plant.segments.push_back({1, {0, 1, 2}, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 1e-4});
  leafless.points = plant.points;
  millimetres = plant;
  for (auto& p : millimetres.points) p *= 1000.0f;
  millimetres.points.push_back(Eigen::Vector3f(300.0f, 200.0f, 100.0f));
  auto r = matchLeaves(empty, plant, LeafTrackingConfig());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("empty"), std::string::npos) << r.error();
  r = matchLeaves(plant, millimetres, LeafTrackingConfig());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("millimetres"), std::string::npos) << r.error();
  r = matchLeaves(plant, leafless, LeafTrackingConfig());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("no leaf segments"), std::string::npos) << r.error();
  PlantLeaves bad_index = plant;
  bad_index.segments[0].indices.push_back(7);
  r = matchLeaves(plant, bad_index, LeafTrackingConfig());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("indexes point 7"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace leaf_probe
