#include "leaf_probe/common/yaml_config.h"

#include <gtest/gtest.h>

namespace leaf_probe {
namespace {

struct Sample {
  double cell_size_m = 0.04;
  int nodes = 5000;
  std::string mode = "fast";
  std::array<double, 3> offset_m{0, 0, 0};
  bool verbose = false;
};

Status readSample(const std::string& text, Sample& s) {
  YamlReader r(YAML::Load(text), "sample.yaml", "");
  r.read("cell_size_m", s.cell_size_m, 0.005, 0.5);
  r.read("nodes", s.nodes, 1, 1000000);
  r.readEnum("mode", s.mode, {"fast", "exact"});
  YamlReader sub = r.child("sub");
  sub.read("offset_m", s.offset_m);
  sub.read("verbose", s.verbose);
  return r.finish();
}

TEST(YamlReader, ReadsKnownKeysAndKeepsDefaults) {
  Sample s;
  Status st = readSample("cell_size_m: 0.02\nsub: {offset_m: [1, 2, 3]}\n", s);
  ASSERT_TRUE(st.ok()) << st.error();
  EXPECT_DOUBLE_EQ(s.cell_size_m, 0.02);
  EXPECT_EQ(s.nodes, 5000);
  EXPECT_DOUBLE_EQ(s.offset_m[2], 3.0);
}

TEST(YamlReader, UnknownKeyNamesFileAndPath) {
  Sample s;
  Status st = readSample("cell_size: 0.02\nsub: {verbos: true}\n", s);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("sample.yaml: unknown key 'cell_size'"), std::string::npos) << st.error();
  EXPECT_NE(st.error().find("unknown key 'sub.verbos'"), std::string::npos) << st.error();
}

TEST(YamlReader, OutOfRangeNamesTheRange) {
  Sample s;
  Status st = readSample("cell_size_m: -1\n", s);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("cell_size_m"), std::string::npos);
  EXPECT_NE(st.error().find("outside [0.005, 0.5]"), std::string::npos) << st.error();
  EXPECT_DOUBLE_EQ(s.cell_size_m, 0.04);
}

TEST(YamlReader, WrongTypesAndSizesAreErrors) {
  Sample s;
  EXPECT_FALSE(readSample("nodes: many\n", s).ok());
  EXPECT_FALSE(readSample("mode: slow\n", s).ok());
  EXPECT_FALSE(readSample("sub: {offset_m: [1, 2]}\n", s).ok());
  EXPECT_FALSE(readSample("cell_size_m: .nan\n", s).ok());
  EXPECT_FALSE(readSample("- a\n- b\n", s).ok());
}

TEST(YamlReader, MissingFileIsAnError) {
  auto r = loadYamlFile("/nonexistent/x.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/nonexistent/x.yaml"), std::string::npos);
}

}  // namespace
}  // namespace leaf_probe

namespace leaf_probe {
namespace {

TEST(YamlReader, AMissingSectionKeepsDefaultsAndLaterKeysStillRead) {
  Sample s;
  YamlReader r(YAML::Load("nodes: 7\nmode: exact\n"), "sample.yaml", "");
  YamlReader missing = r.child("sub");
  missing.read("verbose", s.verbose);
  r.read("nodes", s.nodes, 1, 100);
  r.readEnum("mode", s.mode, {"fast", "exact"});
  Status st = r.finish();
  ASSERT_TRUE(st.ok()) << st.error();
  EXPECT_EQ(s.nodes, 7);
  EXPECT_EQ(s.mode, "exact");
  EXPECT_FALSE(s.verbose);
}

TEST(YamlReader, ReadsEigenVectorsAndKeepsTheDefaultOnAnError) {
  YamlReader r(YAML::Load("eye_m: [0.5, -1, 2]\nshort_m: [1, 2]\n"), "sample.yaml", "view");
  Eigen::Vector3d eye(9, 9, 9), short_m(4, 5, 6), absent(7, 8, 9);
  r.read("eye_m", eye);
  r.read("short_m", short_m);
  r.read("absent_m", absent);
  EXPECT_EQ(eye, Eigen::Vector3d(0.5, -1.0, 2.0));
  EXPECT_EQ(short_m, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(absent, Eigen::Vector3d(7, 8, 9));
  const Status st = r.finish();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("view.short_m"), std::string::npos) << st.error();
  EXPECT_NE(st.error().find("expected 3 numbers, got 2"), std::string::npos) << st.error();
}

}  // namespace
}  // namespace leaf_probe
