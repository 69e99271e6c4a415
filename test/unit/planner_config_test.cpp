#include "leaf_probe/planning/planner_config.h"
#include "leaf_probe/common/package_paths.h"

#include <gtest/gtest.h>

namespace leaf_probe {
namespace {

const std::string kShipped = packageDir() + "/config/planner.yaml";

TEST(PlannerConfig, ShippedFileLoadsWithThePaperDefaults) {
  auto c = loadPlannerConfigFile(kShipped);
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->roadmap.nodes, 5000);
  EXPECT_EQ(c->roadmap.neighbours, 20);
  EXPECT_DOUBLE_EQ(c->roadmap.grid.cell_size_m, 0.04);
  EXPECT_EQ(c->roadmap_file.front(), '/');  // resolved against the config directory
  EXPECT_TRUE(validateGridConfig(c->roadmap.grid).ok());
  auto small = loadPlannerConfigFile(packageDir() + "/test/data/planner_small.yaml");
  ASSERT_TRUE(small.ok()) << small.error();
  EXPECT_EQ(small->roadmap.nodes, 300);
}

TEST(PlannerConfig, UnknownKeysAndBadValuesAreErrorsNamingTheKey) {
  auto typo = loadPlannerConfig(YAML::Load("planner: {roadmap: {nodez: 10}}"), "p.yaml");
  ASSERT_FALSE(typo.ok());
  EXPECT_NE(typo.error().find("nodez"), std::string::npos) << typo.error();
  auto range = loadPlannerConfig(YAML::Load("planner: {grid: {cell_size_m: -1}}"), "p.yaml");
  ASSERT_FALSE(range.ok());
  EXPECT_NE(range.error().find("cell_size_m"), std::string::npos) << range.error();
  auto bounds = loadPlannerConfig(YAML::Load("planner: {grid: {min_m: [1, 0, 0], max_m: [0, 1, 1]}}"), "p.yaml");
  EXPECT_FALSE(bounds.ok());
  // Removed with the lazy connections: an old file naming it is refused with the key, not silently obeyed.
  auto edges = loadPlannerConfig(YAML::Load("planner: {online: {connect_edges: 3}}"), "p.yaml");
  ASSERT_FALSE(edges.ok());
  EXPECT_NE(edges.error().find("connect_edges"), std::string::npos) << edges.error();
  EXPECT_FALSE(loadPlannerConfig(YAML::Load("planner: {online: {escape_lifts_m: [0.1, -1]}}"), "p.yaml").ok());
  auto top = loadPlannerConfig(YAML::Load("planer: {}"), "p.yaml");
  EXPECT_FALSE(top.ok());
  EXPECT_FALSE(loadPlannerConfigFile("/nonexistent/planner.yaml").ok());
  auto empty = loadPlannerConfig(YAML::Load("planner: {}"), "/etc/p.yaml");
  ASSERT_TRUE(empty.ok()) << empty.error();
  EXPECT_EQ(empty->roadmap_file, "/etc/../build/roadmaps/prmce_roadmap.bin");
}

}  // namespace
}  // namespace leaf_probe
