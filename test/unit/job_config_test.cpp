// loadProbeJobConfig: values read with their units, defaults kept, and strictness (unknown keys, bad values).
#include "leaf_probe/probing/job_config.h"

#include <gtest/gtest.h>

namespace leaf_probe {
namespace {

Result<ProbeJobConfig> load(const std::string& text) { return loadProbeJobConfig(YAML::Load(text), "job.yaml"); }

const char* kViews = "  mapping:\n    views:\n      - {eye_m: [0.4, 0.0, 0.7], target_m: [0.8, 0.0, -0.3]}\n";

TEST(JobConfig, ReadsValuesAndKeepsDefaults) {
  auto c = load(std::string("job:\n  num_plants: 3\n  order: paper\n  scanning:\n    canopy_range_m: 0.2\n"
                            "    sweep_retries: 4\n    unobserved_lattice_m: 0.01\n") +
                kViews);
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->num_plants, 3);
  EXPECT_EQ(c->order, VisitOrderKind::kPaper);
  EXPECT_DOUBLE_EQ(c->scan_canopy_range_m, 0.2);
  EXPECT_EQ(c->scan_sweep_retries, 4);
  EXPECT_DOUBLE_EQ(c->coverage.lattice_m, 0.01);
  ASSERT_EQ(c->views.size(), 1u);
  EXPECT_EQ(c->views[0].eye_m, Eigen::Vector3d(0.4, 0.0, 0.7));
  EXPECT_EQ(c->views[0].target_m, Eigen::Vector3d(0.8, 0.0, -0.3));
  const ProbeJobConfig defaults;
  EXPECT_EQ(c->max_candidates_per_segment, defaults.max_candidates_per_segment);
  EXPECT_DOUBLE_EQ(c->scan_max_canopy_range_m, defaults.scan_max_canopy_range_m);
  EXPECT_DOUBLE_EQ(c->fusion_radius_m, defaults.fusion_radius_m);
}

TEST(JobConfig, RefusesUnknownKeysAndBadValues) {
  auto unknown = load(std::string("job:\n  num_plantz: 3\n") + kViews);
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().find("num_plantz"), std::string::npos) << unknown.error();
  auto no_views = load("job:\n  num_plants: 3\n");
  ASSERT_FALSE(no_views);
  EXPECT_NE(no_views.error().find("views"), std::string::npos) << no_views.error();
  auto close = load("job:\n  mapping:\n    views:\n      - {eye_m: [0.4, 0.0, 0.7], target_m: [0.4, 0.0, 0.65]}\n");
  ASSERT_FALSE(close);
  EXPECT_NE(close.error().find("at least 0.1 m from eye_m"), std::string::npos) << close.error();
  auto range = load(std::string("job:\n  scanning:\n    canopy_range_m: 0.3\n    max_canopy_range_m: 0.2\n") + kViews);
  ASSERT_FALSE(range);
  EXPECT_NE(range.error().find("must be at least canopy_range_m"), std::string::npos) << range.error();
  auto order = load(std::string("job:\n  order: fastest\n") + kViews);
  EXPECT_FALSE(order);
}

}  // namespace
}  // namespace leaf_probe
