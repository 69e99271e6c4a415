// JobEvents: where progress, detail and warnings go, and the counters of the stage events.
#include "leaf_probe/probing/job_events.h"

#include <gtest/gtest.h>

namespace leaf_probe {
namespace {

TEST(JobEvents, WarningsAreSaidAndRecorded) {
  std::vector<std::string> said;
  ProbeJobHooks hooks;
  hooks.progress = [&](const std::string& s) { said.push_back(s); };
  JobEvents events(hooks);
  events.say("hello");
  events.warn("lost 3 lines");
  ASSERT_EQ(said.size(), 2u);
  EXPECT_EQ(said[1], "warning: lost 3 lines");
  ASSERT_EQ(events.warnings().size(), 1u);
  EXPECT_EQ(events.warnings()[0], "lost 3 lines");
  // Without a detail hook, detail lines go to the progress stream; with one, only there.
  events.detail("row 1");
  EXPECT_EQ(said.back(), "row 1");
  std::vector<std::string> details;
  hooks.detail = [&](const std::string& s) { details.push_back(s); };
  JobEvents with_detail(hooks);
  with_detail.detail("row 2");
  EXPECT_EQ(details, std::vector<std::string>{"row 2"});
  EXPECT_EQ(said.back(), "row 1");
}

TEST(JobEvents, StageEventsCarryTheCounters) {
  std::vector<JobStageEvent> seen;
  ProbeJobHooks hooks;
  hooks.stage = [&](const JobStageEvent& e) { seen.push_back(e); };
  JobEvents events(hooks);
  events.report(JobStageEvent::Stage::kScanning, 2, 4);
  events.startProbing(5);
  events.attemptRecorded();
  events.attemptRecorded();
  EXPECT_EQ(events.segmentFinished(true), 1u);
  EXPECT_EQ(events.segmentFinished(false), 2u);
  events.report(JobStageEvent::Stage::kProbing, 1, 4, 3, 7, 0, 2);
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0].stage, JobStageEvent::Stage::kScanning);
  EXPECT_EQ(seen[0].plant, 2);
  EXPECT_EQ(seen[0].plants, 4);
  EXPECT_EQ(seen[0].segments_total, 0u);
  EXPECT_EQ(seen[0].plant_id, -1);  // no id given: none
  EXPECT_EQ(seen[0].segment_id, -1);
  const JobStageEvent& e = seen[1];
  EXPECT_EQ(e.target, 3);
  EXPECT_EQ(e.targets, 7);
  EXPECT_EQ(e.plant_id, 0);  // the ids of the files and rviz (from 0), beside the counts (from 1)
  EXPECT_EQ(e.segment_id, 2);
  EXPECT_EQ(e.attempted, 2u);
  EXPECT_EQ(e.probed, 1u);
  EXPECT_EQ(e.segments_done, 2u);
  EXPECT_EQ(e.segments_total, 5u);
  // No hooks: nothing to call, nothing fails.
  JobEvents silent;
  silent.say("x");
  silent.warn("y");
  silent.report(JobStageEvent::Stage::kMapping);
  EXPECT_EQ(silent.warnings().size(), 1u);
}

}  // namespace
}  // namespace leaf_probe
