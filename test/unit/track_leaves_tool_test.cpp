// The track_leaves command-line tool (build/bin/track_leaves) on two days of a grown simulated plant written as
// XYZ text: one entry per leaf identity, each position an input point on that leaf, and clear errors for a cloud
// in millimetres, an empty cloud and a plant without leaves.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>

#include "../support/grown_plant_scan.h"
#include "../support/tool_run.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;

using test::ToolRun;
ToolRun run(const std::string& arguments) { return test::runTool("track_leaves", arguments); }

void writeXyz(const std::vector<Eigen::Vector3f>& points, const fs::path& path, float scale = 1.0f) {
  std::ofstream out(path);
  out << "# x y z (metres)\n";
  for (const auto& p : points) out << p.x() * scale << " " << p.y() * scale << " " << p.z() * scale << "\n";
}

int labelAt(const test::DayScan& scan, const Eigen::Vector3d& p) {
  size_t best = 0;
  double best_d = 1e9;
  for (size_t i = 0; i < scan.points.size(); ++i) {
    const double d = (scan.points[i].cast<double>() - p).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  EXPECT_LT(best_d, 1e-10) << "a reported position is not an input point";
  return scan.labels[best];
}

std::optional<Eigen::Vector3d> parsePoint(const std::string& text) {
  if (text == "null") return std::nullopt;
  Eigen::Vector3d p;
  std::sscanf(text.c_str(), "[%lf, %lf, %lf]", &p.x(), &p.y(), &p.z());
  return p;
}

class TrackLeavesTool : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("track_leaves_tool_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(TrackLeavesTool, OneEntryPerLeafWithPointsOnIt) {
  PlantSpec plant;
  plant.species = "artificial";
  plant.seed = 201;
  plant.leaf_count = 7;
  plant.leaf_length_scale = 1.2;
  plant.leaf_width_scale = 1.7;
  plant.droop_scale = 0.7;
  plant.age_days = referenceAgeDays("artificial") - 1.0;
  WorldConfig world;
  world.seed = 9;
  world.pot_turn_deg = 30.0;
  world.pot_shift_m = 0.01;
  world.day = 1;
  const test::DayScan before = test::scanDay(sceneOnDay(test::onePotScene(plant), world), 11);
  world.day = 2;
  const test::DayScan after = test::scanDay(sceneOnDay(test::onePotScene(plant), world), 12, 1);  // leaf 1 cut
  writeXyz(before.points, dir_ / "before.xyz");
  writeXyz(after.points, dir_ / "after.xyz");
  const ToolRun r = run("--before " + (dir_ / "before.xyz").string() + " --after " + (dir_ / "after.xyz").string() +
                        " --out " + (dir_ / "out.json").string() + " --auto --verbose");
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  std::printf("%s", r.out.c_str());
  std::ifstream in(dir_ / "out.json");
  const std::string json((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::regex entry(
      R"re(\{"id": (\d+), "status": "(\w+)", "before": (null|\[[^\]]*\]), "after": (null|\[[^\]]*\])\})re");
  int entries = 0, matched = 0, wrong = 0, missing_cut = 0, new_count = 0;
  std::map<int, int> ids;
  for (auto it = std::sregex_iterator(json.begin(), json.end(), entry); it != std::sregex_iterator(); ++it) {
    ++entries;
    ++ids[std::stoi((*it)[1])];
    const std::string status = (*it)[2];
    const auto b = parsePoint((*it)[3]), a = parsePoint((*it)[4]);
    EXPECT_TRUE(b || a);
    const int lb = b ? labelAt(before, *b) : -100, la = a ? labelAt(after, *a) : -100;
    if (b) {
      EXPECT_GE(lb, 0) << "before position not on a leaf";
    }
    if (a) {
      EXPECT_GE(la, 0) << "after position not on a leaf";
    }
    if (status == "matched") {
      ++matched;
      wrong += lb != la;
    }
    if (status == "missing") missing_cut += lb == 1;
    if (status == "new") ++new_count;
  }
  for (const auto& [id, count] : ids) EXPECT_EQ(count, 1) << "id " << id << " twice";
  std::printf("%d entries: %d matched (%d wrong), %d new, cut leaf missing: %d\n", entries, matched, wrong, new_count,
              missing_cut);
  EXPECT_GT(matched, 4);
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(missing_cut, 1);
  EXPECT_NE(json.find("\"registration\""), std::string::npos);
}

TEST_F(TrackLeavesTool, BadCloudsAreClearErrors) {
  PlantSpec plant;
  plant.seed = 202;
  const test::DayScan scan = test::scanDay(test::onePotScene(plant), 3);
  writeXyz(scan.points, dir_ / "plant.xyz");
  writeXyz(scan.points, dir_ / "plant_mm.xyz", 1000.0f);
  std::ofstream(dir_ / "empty.xyz") << "# nothing\n";
  std::vector<Eigen::Vector3f> stem;  // a bare stick: no leaf
  for (int i = 0; i < 3000; ++i)
    stem.emplace_back(0.85f + 0.003f * std::cos(i * 0.7f), 0.003f * std::sin(i * 0.7f), -0.35f + 0.0001f * i);
  writeXyz(stem, dir_ / "stem.xyz");
  const std::string out = " --out " + (dir_ / "out.json").string() + " --auto";
  const std::string plant_arg = (dir_ / "plant.xyz").string();
  ToolRun r = run("--before " + plant_arg + " --after " + (dir_ / "plant_mm.xyz").string() + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("millimetres"), std::string::npos) << r.err;
  r = run("--before " + (dir_ / "empty.xyz").string() + " --after " + plant_arg + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("empty"), std::string::npos) << r.err;
  r = run("--before " + plant_arg + " --after " + (dir_ / "stem.xyz").string() + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("no leaves"), std::string::npos) << r.err;
  r = run("--before " + plant_arg + " --after " + plant_arg + out + " --pot-before 1,2");
  EXPECT_EQ(r.exit_code, 2) << r.err;
}

}  // namespace
}  // namespace leaf_probe
