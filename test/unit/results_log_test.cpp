#include "leaf_probe/probing/results_log.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace leaf_probe {
namespace {

class ResultsLogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("results_log_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  static ProbeAttempt attempt(int candidate, ProbeOutcome outcome) {
    ProbeAttempt a;
    a.plant_id = 2;
    a.segment_id = 7;
    a.candidate_id = candidate;
    a.target_m = {0.85, -0.15, -0.1 + candidate * 0.01};
    a.normal = Eigen::Vector3d(0.1, 0.0, 1.0).normalized();
    a.outcome = outcome;
    a.reason = "reason, with a comma and \"quotes\"";
    if (outcome == ProbeOutcome::kProbed) {
      JointVector q;
      q << 0.1, -1.2, 1.3, -1.6, -1.57, 0.2 + candidate;
      a.joint_goal = q;
      a.position_error_m = 0.0002;
      a.angle_error_deg = 0.12;
    }
    a.planning = {0.3, 0.05, 0.2, 0.55};
    a.tool_travel_m = 0.9;
    a.elbow_travel_m = 0.7;
    a.motion_s = 1.25 + candidate;
    if (candidate == 0) a.long_move = "via home, \"far\"";
    return a;
  }

  std::filesystem::path dir_;
};

TEST_F(ResultsLogTest, RoundTripsEveryField) {
  auto log = ResultsLog::open(dir_.string(), false, {"raman_6mm", "0123456789ab"});
  ASSERT_TRUE(log.ok()) << log.error();
  ASSERT_TRUE(log->append(attempt(0, ProbeOutcome::kProbed)).ok());
  ASSERT_TRUE(log->append(attempt(1, ProbeOutcome::kNoPath)).ok());
  auto read = ResultsLog::readCsv(log->path());
  ASSERT_TRUE(read.ok()) << read.error();
  ASSERT_EQ(read->size(), 2u);
  const ProbeAttempt& a = (*read)[0];
  EXPECT_EQ(a.key(), std::make_tuple(2, 7, 0));
  EXPECT_NEAR((a.target_m - attempt(0, ProbeOutcome::kProbed).target_m).norm(), 0.0, 1e-9);
  ASSERT_TRUE(a.joint_goal.has_value());
  EXPECT_NEAR((*a.joint_goal)[5], 0.2, 1e-9);
  EXPECT_EQ(a.reason, "reason, with a comma and \"quotes\"");
  EXPECT_EQ(a.outcome, ProbeOutcome::kProbed);
  EXPECT_NEAR(*a.angle_error_deg, 0.12, 1e-9);
  EXPECT_NEAR(a.motion_s, 1.25, 1e-9);
  EXPECT_EQ(a.long_move, "via home, \"far\"");
  EXPECT_NEAR((*read)[1].motion_s, 2.25, 1e-9);
  EXPECT_EQ((*read)[1].long_move, "");
  EXPECT_FALSE((*read)[1].joint_goal.has_value());
  EXPECT_FALSE((*read)[1].position_error_m.has_value());
  EXPECT_EQ((*read)[1].outcome, ProbeOutcome::kNoPath);
  for (const ProbeAttempt& row : *read) {  // every row says which job wrote it
    EXPECT_EQ(row.probe, "raman_6mm");
    EXPECT_EQ(row.job_id, "0123456789ab");
  }
}

TEST_F(ResultsLogTest, NeverOverwritesWithoutResume) {
  ASSERT_TRUE(ResultsLog::open(dir_.string(), false).ok());
  auto again = ResultsLog::open(dir_.string(), false);
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().find("resume"), std::string::npos) << again.error();
}

TEST_F(ResultsLogTest, ResumeOfAFolderWithoutRowsIsAnError) {
  auto log = ResultsLog::open((dir_ / "never_ran").string(), true);
  ASSERT_FALSE(log.ok());
  EXPECT_NE(log.error().find("nothing to resume"), std::string::npos) << log.error();
  EXPECT_EQ(log.code(), ErrorCode::kInvalidInput);
}

TEST_F(ResultsLogTest, AResumeKeepsEarlierRowsApartFromThisRunsNumbers) {
  {
    auto log = ResultsLog::open(dir_.string(), false);
    ASSERT_TRUE(log.ok());
    ASSERT_TRUE(log->append(attempt(0, ProbeOutcome::kProbed)).ok());
    ASSERT_TRUE(log->append(attempt(1, ProbeOutcome::kExecutionFailed)).ok());
    EXPECT_TRUE(log->done(attempt(0, ProbeOutcome::kProbed)));
    EXPECT_FALSE(log->done(attempt(1, ProbeOutcome::kProbed))) << "cut short while the arm moved: not done";
  }
  auto log = ResultsLog::open(dir_.string(), true);
  ASSERT_TRUE(log.ok()) << log.error();
  EXPECT_EQ(log->attempts().size(), 2u) << "the interrupted row stays in the log";
  EXPECT_EQ(log->earlierRows(), 2u);
  // The resumed job scans again and numbers its segments anew: an earlier row's number says nothing about today's
  // segment of that number (ProbingStage places earlier rows by where they were taken).
  EXPECT_FALSE(log->done(attempt(0, ProbeOutcome::kProbed)));
  ASSERT_TRUE(log->append(attempt(0, ProbeOutcome::kUnreachable)).ok());
  EXPECT_TRUE(log->done(attempt(0, ProbeOutcome::kProbed))) << "this run's rows count by their numbers";
  EXPECT_EQ(log->earlierRows(), 2u);
  EXPECT_FALSE(std::filesystem::exists(log->path() + ".rewrite")) << "the rewrite is renamed into place";
}

TEST_F(ResultsLogTest, ResumeKeepsRowsAndDropsATruncatedLastLine) {
  {
    auto log = ResultsLog::open(dir_.string(), false);
    ASSERT_TRUE(log.ok());
    ASSERT_TRUE(log->append(attempt(0, ProbeOutcome::kProbed)).ok());
    ASSERT_TRUE(log->append(attempt(1, ProbeOutcome::kUnreachable)).ok());
  }
  // A crash in the middle of writing the third row.
  std::ofstream(dir_ / "probe_attempts.csv", std::ios::app) << "2,7,2,0.85,-0.15";
  auto log = ResultsLog::open(dir_.string(), true);
  ASSERT_TRUE(log.ok()) << log.error();
  EXPECT_EQ(log->attempts().size(), 2u);
  EXPECT_EQ(log->earlierRows(), 2u) << "the truncated third row is dropped";
  ASSERT_TRUE(log->append(attempt(2, ProbeOutcome::kProbed)).ok());
  auto read = ResultsLog::readCsv(log->path());
  ASSERT_TRUE(read.ok()) << read.error();
  EXPECT_EQ(read->size(), 3u);
}

TEST_F(ResultsLogTest, ResumesAFileWrittenBeforeTheMotionColumns) {
  std::filesystem::create_directories(dir_);
  std::ofstream(dir_ / "probe_attempts.csv")
      << "plant,segment,candidate,target_x_m,target_y_m,target_z_m,normal_x,normal_y,normal_z,q1,q2,q3,q4,q5,q6,"
         "outcome,reason,connect_ms,search_ms,smoothing_ms,total_ms,tool_travel_m,elbow_travel_m,"
         "position_error_m,angle_error_deg\n"
      << "1,3,0,0.8,0.1,-0.1,0,0,1,,,,,,,unreachable,\"no IK\",0,0,0,0,0,0,,\n";
  auto log = ResultsLog::open(dir_.string(), true);
  ASSERT_TRUE(log.ok()) << log.error();
  ASSERT_EQ(log->attempts().size(), 1u);
  EXPECT_EQ(log->attempts()[0].outcome, ProbeOutcome::kUnreachable);
  EXPECT_EQ(log->attempts()[0].motion_s, 0.0);
  ASSERT_TRUE(log->append(attempt(1, ProbeOutcome::kProbed)).ok());
  auto read = ResultsLog::readCsv(log->path());  // rewritten with the current header
  ASSERT_TRUE(read.ok()) << read.error();
  EXPECT_EQ(read->size(), 2u);
}

TEST_F(ResultsLogTest, RejectsForeignFiles) {
  std::filesystem::create_directories(dir_);
  std::ofstream(dir_ / "probe_attempts.csv") << "a,b,c\n1,2,3\n";
  auto log = ResultsLog::open(dir_.string(), true);
  ASSERT_FALSE(log.ok());
  EXPECT_NE(log.error().find("header"), std::string::npos);
}

}  // namespace
}  // namespace leaf_probe
