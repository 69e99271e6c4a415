// Path checks and the programs the driver sends; the programs are checked with the fake controller's URScript
// parser (an independent reader of the same language).
#include <gtest/gtest.h>

#include "leaf_probe/driver/ur_script.h"
#include "leaf_probe/fake_ur/fake_ur_script.h"

namespace leaf_probe {
namespace {

using namespace ur;

const JointVector kStart = (JointVector() << 0.1, -1.2, 1.3, -1.6, -1.57, 0.2).finished();

std::vector<JointVector> line(int n, double step) {
  std::vector<JointVector> path;
  for (int i = 0; i < n; ++i) path.push_back(kStart + JointVector::Constant(step * i));
  return path;
}

TEST(UrPathCheck, AcceptsAGoodPath) { EXPECT_TRUE(checkPath(line(5, 0.1), kStart, PathLimits{}).ok()); }

TEST(UrPathCheck, RejectsEachKindOfBadPath) {
  const PathLimits limits;
  EXPECT_FALSE(checkPath({}, kStart, limits).ok());
  auto path = line(5, 0.1);
  path[2][3] = std::nan("");
  auto s = checkPath(path, kStart, limits);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("waypoint 2: joint 4 is not finite"), std::string::npos) << s.error();
  path = line(5, 0.1);
  path[3][0] = 7.0;
  s = checkPath(path, kStart, limits);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("outside"), std::string::npos) << s.error();
  path = line(5, 0.1);
  path[4][5] += 4.0;
  s = checkPath(path, kStart, limits);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("jumps"), std::string::npos) << s.error();
  s = checkPath(line(5, 0.1), kStart + JointVector::Constant(0.05), limits);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("from the current joints"), std::string::npos) << s.error();
}

TEST(UrScript, MovejProgramParsesAndCarriesTheWaypoints) {
  MotionParameters p;
  p.blend_radius_m = 0.05;
  const auto path = line(4, 0.2);
  const std::string program = movejProgram(path, p, 0.5);
  auto parsed = parseUrScript(program);
  ASSERT_TRUE(parsed.ok()) << parsed.error() << "\n" << program;
  ASSERT_EQ(parsed->commands.size(), 5u);  // textmsg + 4 movej
  for (size_t i = 0; i < path.size(); ++i) {
    const auto& c = parsed->commands[i + 1];
    EXPECT_EQ(c.function, "movej");
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(c.arg("q", 0)->numbers[j], path[i][j], 1e-6);
    EXPECT_NEAR(c.number("v", 2, -1), 0.5 * p.joint_speed_rad_s, 1e-6);
    EXPECT_NEAR(c.number("a", 1, -1), 0.5 * p.joint_acceleration_rad_s2, 1e-6);
    const double r = c.number("r", 4, -1);
    if (i == 0 || i + 1 == path.size()) {
      EXPECT_EQ(r, 0.0);
    } else {
      EXPECT_NEAR(r, std::min(0.05, 0.5 * 0.2 * p.blend_reach_m_per_rad), 1e-6);
    }
  }
}

TEST(UrScript, ServojProgramTimesStepsAndEndsWithStopj) {
  MotionParameters p;
  const auto path = line(20, 0.004);
  const std::string program = servojProgram(path, {}, p, 1.0);
  auto parsed = parseUrScript(program);
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  ASSERT_EQ(parsed->commands.size(), 22u);
  EXPECT_EQ(parsed->commands.back().function, "stopj");
  // 0.004 rad at 0.5 rad/s = 0.008 s per step.
  EXPECT_NEAR(parsed->commands[5].number("t", 3, -1), 0.008, 1e-6);
  const auto times = servoStepTimes(path, std::vector<double>(20, 0.05), p, 0.5);
  EXPECT_NEAR(times[3], 0.1, 1e-9);  // the path's own timing, stretched by the speed scale
}

TEST(UrScript, MovelProgramUsesToolSpeedsAndJointTargets) {
  MotionParameters p;
  const auto path = line(3, 0.1);
  auto parsed = parseUrScript(movelProgram(path, p, 0.5));
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  ASSERT_EQ(parsed->commands.size(), 4u);
  const auto& c = parsed->commands[3];
  EXPECT_EQ(c.function, "movel");
  EXPECT_FALSE(c.arg("pose", 0)->is_pose);  // joint positions: the controller applies its own FK and TCP
  EXPECT_NEAR(c.arg("pose", 0)->numbers[2], path[2][2], 1e-6);
  EXPECT_NEAR(c.number("v", 2, -1), 0.5 * p.tool_speed_m_s, 1e-9);
  EXPECT_NEAR(c.number("a", 1, -1), 0.5 * p.tool_acceleration_m_s2, 1e-9);
}

TEST(UrScript, StopjAndEstimates) {
  auto parsed = parseUrScript(stopjProgram(3.0));
  ASSERT_TRUE(parsed.ok());
  EXPECT_EQ(parsed->commands[0].function, "stopj");
  MotionParameters p;
  EXPECT_NEAR(largestStep(line(3, 0.3)), 0.3, 1e-12);
  EXPECT_GT(estimateMovejDuration(line(3, 0.3), p, 1.0), 0.6 / p.joint_speed_rad_s);
}

}  // namespace
}  // namespace leaf_probe
