#include "leaf_probe/fake_ur/fake_ur_script.h"

#include <gtest/gtest.h>

namespace leaf_probe {
namespace {

TEST(FakeUrScriptTest, SingleMoveJWithKeywords) {
  auto p = parseUrScript("movej([0.1, -1.2, 1.0, -1.5, -1.57, 0], a=1.4, v=1.05, t=0, r=0)\n");
  ASSERT_TRUE(p.ok()) << p.error();
  ASSERT_EQ(p->commands.size(), 1u);
  const UrScriptCommand& c = p->commands[0];
  EXPECT_EQ(c.function, "movej");
  ASSERT_NE(c.arg("q", 0), nullptr);
  EXPECT_DOUBLE_EQ(c.arg("q", 0)->numbers[1], -1.2);
  EXPECT_DOUBLE_EQ(c.number("a", 1, 0), 1.4);
  EXPECT_DOUBLE_EQ(c.number("v", 2, 0), 1.05);
  EXPECT_DOUBLE_EQ(c.number("missing", 9, 7.0), 7.0);
}

TEST(FakeUrScriptTest, PositionalArgumentsAndPoses) {
  auto p = parseUrScript("movel(p[0.5, 0.1, 0.3, 0, 3.14, 0], 1.2, 0.25)");
  ASSERT_TRUE(p.ok()) << p.error();
  const UrScriptCommand& c = p->commands[0];
  EXPECT_TRUE(c.arg("pose", 0)->is_pose);
  EXPECT_DOUBLE_EQ(c.number("a", 1, 0), 1.2);
  EXPECT_DOUBLE_EQ(c.number("v", 2, 0), 0.25);
}

TEST(FakeUrScriptTest, DefBlockWithComments) {
  auto p = parseUrScript(
      "def leaf_probe_path():\n"
      "  # approach\n"
      "  movej([0,0,0,0,0,0], a=2.0, v=1.0)\n"
      "  servoj([0,0,0.1,0,0,0], 0, 0, 0.008, 0.1, 300)\n"
      "  sleep(0.5)\n"
      "  stopj(2.0)\n"
      "  textmsg(\"done, ok\")\n"
      "end\n");
  ASSERT_TRUE(p.ok()) << p.error();
  EXPECT_EQ(p->name, "leaf_probe_path");
  ASSERT_EQ(p->commands.size(), 5u);
  EXPECT_DOUBLE_EQ(p->commands[1].number("t", 3, 0), 0.008);
  EXPECT_EQ(p->commands[4].arg("s", 0)->text, "done, ok");
}

TEST(FakeUrScriptTest, SetupStatements) {
  auto p = parseUrScript(
      "def setup():\n  set_tcp(p[0.0866, 0.0268, 0.2485, 0, 0, 0])\n  set_payload(1.2)\n"
      "  set_standard_digital_out(0, True)\nend\n");
  ASSERT_TRUE(p.ok()) << p.error();
  ASSERT_EQ(p->commands.size(), 3u);
  EXPECT_DOUBLE_EQ(p->commands[0].arg("pose", 0)->numbers[2], 0.2485);
  EXPECT_DOUBLE_EQ(p->commands[2].number("value", 1, -1.0), 1.0);     // True
  EXPECT_FALSE(parseUrScript("set_tcp([0, 0, 0.1, 0, 0, 0])").ok());  // a pose, not a list
}

TEST(FakeUrScriptTest, MalformedLinesAreErrorsNamingTheLine) {
  const char* bad[] = {
      "movej([0,0,0,0,0], a=1)",            // five joints
      "movej([0,0,0,0,0,0], a=fast)",       // not a number
      "movej([0,0,0,0,0,0]",                // unbalanced
      "explode()",                          // unsupported
      "movej(a=1, [0,0,0,0,0,0])",          // positional after keyword
      "def p():\n movej([0,0,0,0,0,0])\n",  // no end
      "end",
      "",
      "movej([0,0,0,0,0,0])\nmovej([0,0,0,0,0,0])",  // two statements without def
  };
  for (const char* text : bad) {
    auto p = parseUrScript(text);
    EXPECT_FALSE(p.ok()) << text;
  }
  auto p = parseUrScript("def p():\n  movej([0,0,0,0,0,0])\n  movej([0,0,0,0,0])\nend\n");
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.error().find("line 3"), std::string::npos) << p.error();
}

}  // namespace
}  // namespace leaf_probe
