// The segment_plants command-line tool (build/bin/segment_plants) on generated clouds: its JSON, its errors and
// exit codes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <string>
#include <vector>

#include "../support/crossing_plants.h"
#include "../support/tool_run.h"

namespace {

namespace fs = std::filesystem;

using leaf_probe::test::ToolRun;
ToolRun run(const std::string& arguments) { return leaf_probe::test::runTool("segment_plants", arguments); }

/// The numbers of every `"key": [x, y, z]` in order.
std::vector<Eigen::Vector3d> vectorsOf(const std::string& json, const std::string& key) {
  const std::regex pattern("\"" + key + "\": \\[([-0-9.e+]+), ([-0-9.e+]+), ([-0-9.e+]+)\\]");
  std::vector<Eigen::Vector3d> out;
  for (std::sregex_iterator it(json.begin(), json.end(), pattern), end; it != end; ++it) {
    out.emplace_back(std::stod((*it)[1]), std::stod((*it)[2]), std::stod((*it)[3]));
  }
  return out;
}

std::vector<int> integersOf(const std::string& json, const std::string& key) {
  const std::regex pattern("\"" + key + "\": ([0-9]+)");
  std::vector<int> out;
  for (std::sregex_iterator it(json.begin(), json.end(), pattern), end; it != end; ++it) {
    out.push_back(std::stoi((*it)[1]));
  }
  return out;
}

// Three plant-like blobs (Gaussian, 4 cm spread) inside the shipped crop box, given out of y order, plus a floor
// below the crop box that must not join any plant.
const std::vector<Eigen::Vector3d> kCentres = {{0.9, 0.05, -0.25}, {0.8, -0.5, -0.2}, {0.8, 0.5, -0.15}};
constexpr int kPointsPerBlob = 2000;

class SegmentPlantsTool : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("segment_plants_tool_" + std::to_string(getpid()));
    fs::create_directories(dir_);
    std::ofstream out(cloud());
    out << "# x y z (metres)\n";
    std::mt19937 rng(5);
    std::normal_distribution<double> spread(0.0, 0.04);
    for (const auto& c : kCentres) {
      for (int i = 0; i < kPointsPerBlob; ++i) {
        out << c.x() + spread(rng) << " " << c.y() + spread(rng) << " " << c.z() + spread(rng) << "\n";
      }
    }
    for (int i = 0; i < 1000; ++i) out << 0.4 + 0.001 * i << " " << -0.8 + 0.0016 * i << " -0.56\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string cloud() const { return (dir_ / "blobs.xyz").string(); }

  fs::path dir_;
};

TEST_F(SegmentPlantsTool, FindsTheThreeBlobsInVisitOrder) {
  ASSERT_TRUE(fs::exists(leaf_probe::test::toolPath("segment_plants"))) << leaf_probe::test::toolPath("segment_plants");
  const ToolRun r = run("--cloud " + cloud() + " --k 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto centroids = vectorsOf(r.out, "centroid"), mins = vectorsOf(r.out, "min"), maxs = vectorsOf(r.out, "max");
  ASSERT_EQ(centroids.size(), 3u) << r.out;
  ASSERT_EQ(mins.size(), 3u);
  ASSERT_EQ(maxs.size(), 3u);
  EXPECT_EQ(integersOf(r.out, "id"), (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(integersOf(r.out, "points"), (std::vector<int>{kPointsPerBlob, kPointsPerBlob, kPointsPerBlob}));
  const std::vector<Eigen::Vector3d> by_y = {kCentres[1], kCentres[0], kCentres[2]};
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_LT((centroids[i] - by_y[i]).norm(), 0.005) << i << ": " << centroids[i].transpose();
    // The boxes span the central 99.5 % of a 4 cm Gaussian: about +-2.8 sigma.
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(maxs[i][a] - by_y[i][a], 0.112, 0.02) << i << " axis " << a;
      EXPECT_NEAR(by_y[i][a] - mins[i][a], 0.112, 0.02) << i << " axis " << a;
    }
  }
  EXPECT_NE(r.out.find("\"timing_ms\": {\"load\": "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"clustering\": "), std::string::npos);
}

TEST_F(SegmentPlantsTool, TheCropBoxSelectsThePlants) {
  const ToolRun r = run("--cloud " + cloud() + " --k 2 --crop 0.6,-0.2,-0.5,1.1,0.8,0.2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto centroids = vectorsOf(r.out, "centroid");
  ASSERT_EQ(centroids.size(), 2u) << r.out;
  EXPECT_LT((centroids[0] - kCentres[0]).norm(), 0.005);
  EXPECT_LT((centroids[1] - kCentres[2]).norm(), 0.005);
}

TEST_F(SegmentPlantsTool, ErrorsSayWhatIsWrongWithTheirExitCodes) {
  auto expectFailure = [](const ToolRun& r, int code, const std::string& reason) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    EXPECT_NE(r.err.find(reason), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  };
  expectFailure(run("--cloud " + (dir_ / "missing.pcd").string() + " --k 3"), 1, "cannot");
  expectFailure(run("--cloud " + cloud() + " --k 0"), 1, "at least 1");
  expectFailure(run("--cloud " + cloud() + " --k 3 --crop 1,2,3"), 2, "expected six numbers");
  expectFailure(run("--cloud " + cloud() + " --k 3 --crop 1,0,0,0.5,1,1"), 1, "below its maximum");
  expectFailure(run("--cloud " + cloud() + " --k 7000"), 1, "more plants (7000) than points inside the crop box");
  expectFailure(run("--cloud " + cloud() + " --k 3 --crop 2,2,2,3,3,3"), 1, "more plants (3) than points");
  expectFailure(run("--cloud " + cloud()), 2, "--k");  // the shipped method is kmeans
  // Connectivity with no count: the blobs stand on no pot with a stem (a dense blob can hold a circle, which has
  // nothing above its "rim"): k-means needs the count.
  expectFailure(run("--cloud " + cloud() + " --method connectivity"), 1, "give the number of plants (--plants)");
  expectFailure(run("--cloud " + cloud() + " --method knn --k 3"), 2, "connectivity or kmeans");
  expectFailure(run("--cloud " + cloud() + " --k three"), 2, "three");
  const ToolRun help = run("--help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--crop"), std::string::npos);
  EXPECT_NE(help.out.find("--labels"), std::string::npos);
  EXPECT_NE(help.out.find("--method"), std::string::npos);
}

std::vector<int> readLabels(const fs::path& file) {
  std::ifstream in(file);
  std::vector<int> labels;
  int v = 0;
  while (in >> v) labels.push_back(v);
  return labels;
}

TEST_F(SegmentPlantsTool, KmeansLabelsEveryInputPointInOrder) {
  const fs::path labels = dir_ / "labels.txt";
  const ToolRun r = run("--cloud " + cloud() + " --k 3 --method kmeans --labels " + labels.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"method\": \"kmeans\""), std::string::npos) << r.out;
  const std::vector<int> l = readLabels(labels);
  ASSERT_EQ(l.size(), 3u * kPointsPerBlob + 1000u);
  // Input order: blob 0 (y 0.05: id 1), blob 1 (y -0.5: id 0), blob 2 (y 0.5: id 2), then the floor (-1).
  const int expected[] = {1, 0, 2};
  for (int b = 0; b < 3; ++b) {
    int right = 0;
    for (int i = 0; i < kPointsPerBlob; ++i) right += l[b * kPointsPerBlob + i] == expected[b];
    EXPECT_EQ(right, kPointsPerBlob) << "blob " << b;
  }
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(l[3 * kPointsPerBlob + i], -1) << i;
}

TEST_F(SegmentPlantsTool, ConnectivityCountsThePotsAndLabelsEveryPoint) {
  // A generated chamber of plants whose leaves cross: no --k, the count is the pots found.
  const leaf_probe::test::CrossingScene scene = leaf_probe::test::crossingScene(4);
  const fs::path file = dir_ / "chamber.xyz", labels = dir_ / "chamber_labels.txt";
  {
    std::ofstream out(file);
    for (const Eigen::Vector3f& p : scene.points) out << p.x() << " " << p.y() << " " << p.z() << "\n";
  }
  const int n = static_cast<int>(scene.pot_centres_m.size());
  const ToolRun r = run("--cloud " + file.string() + " --method connectivity --labels " + labels.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"method\": \"connectivity\""), std::string::npos) << r.out;
  EXPECT_EQ(static_cast<int>(integersOf(r.out, "points").size()), n) << r.out;
  EXPECT_NE(r.out.find("\"warnings\": []"), std::string::npos) << r.out;
  const std::vector<int> l = readLabels(labels);
  ASSERT_EQ(l.size(), scene.points.size());
  // Every truth plant's points mostly under one id, a different one per plant; the floor is -1.
  std::vector<int> majority(n, -1);
  for (int p = 0; p < n; ++p) {
    std::vector<int> votes(n + 1, 0);
    for (size_t i = 0; i < l.size(); ++i) {
      if (scene.plant[i] == p && l[i] >= 0 && l[i] < n) ++votes[l[i]];
    }
    majority[p] = static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
  }
  std::vector<int> sorted = majority;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::unique(sorted.begin(), sorted.end()) - sorted.begin(), n);
  for (size_t i = 0; i < l.size(); ++i) {
    if (scene.kind[i] == leaf_probe::test::CrossingScene::kFloor) {
      ASSERT_EQ(l[i], -1) << i;
    }
  }
  // A count that disagrees is reported on stderr and in the JSON, and the pots win.
  const ToolRun more = run("--cloud " + file.string() + " --method connectivity --k " + std::to_string(n + 2));
  ASSERT_EQ(more.exit_code, 0) << more.err;
  EXPECT_EQ(static_cast<int>(integersOf(more.out, "points").size()), n);
  EXPECT_NE(more.err.find("asked for " + std::to_string(n + 2) + " plants"), std::string::npos) << more.err;
}

}  // namespace
