// probe_coordinator over the in-process simulated chamber: the run_job action runs the job end to end with
// feedback, refuses a second goal while one runs and a results folder it would overwrite, and a cancelled job keeps
// its rows and resumes.
#include <actionlib/client/simple_action_client.h>
#include <gtest/gtest.h>
#include <leaf_probe/RunJobAction.h>
#include <ros/ros.h>

#include <filesystem>
#include <fstream>
#include <mutex>

namespace {

namespace fs = std::filesystem;
using Client = actionlib::SimpleActionClient<leaf_probe::RunJobAction>;
constexpr double kStartupTimeoutS = 30.0;
constexpr double kJobTimeoutS = 300.0;

size_t rowsIn(const fs::path& csv) {
  std::ifstream in(csv);
  size_t lines = 0;
  for (std::string line; std::getline(in, line);) ++lines;
  return lines > 0 ? lines - 1 : 0;  // header
}

class ProbeCoordinatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(client_.waitForServer(ros::Duration(kStartupTimeoutS)))
        << "run_job did not appear: probe_coordinator did not start";
  }
  leaf_probe::RunJobGoal goal(const std::string& name) {
    leaf_probe::RunJobGoal g;
    g.num_plants = 4;
    g.probe = "raman_6mm";
    g.results_dir = (fs::temp_directory_path() / ("leaf_probe_coordinator_itest_" + name)).string();
    return g;
  }
  Client client_{"run_job", true};
};

TEST_F(ProbeCoordinatorTest, RunsTheJobWithFeedbackAndRefusesToOverwrite) {
  leaf_probe::RunJobGoal g = goal("full");
  fs::remove_all(g.results_dir);
  std::mutex mutex;
  std::vector<leaf_probe::RunJobFeedback> feedback;
  client_.sendGoal(g, Client::SimpleDoneCallback(), Client::SimpleActiveCallback(),
                   [&](const leaf_probe::RunJobFeedbackConstPtr& f) {
                     std::lock_guard<std::mutex> lock(mutex);
                     feedback.push_back(*f);
                   });
  // A second goal while the job runs is rejected; the running one goes on.
  Client second("run_job", true);
  ASSERT_TRUE(second.waitForServer(ros::Duration(kStartupTimeoutS)));
  second.sendGoal(goal("second"));
  ASSERT_TRUE(second.waitForResult(ros::Duration(kStartupTimeoutS)));
  EXPECT_EQ(second.getState(), actionlib::SimpleClientGoalState::REJECTED);
  EXPECT_NE(second.getResult()->message.find("already running"), std::string::npos) << second.getResult()->message;

  ASSERT_TRUE(client_.waitForResult(ros::Duration(kJobTimeoutS)));
  ASSERT_EQ(client_.getState(), actionlib::SimpleClientGoalState::SUCCEEDED) << client_.getResult()->message;
  const auto result = client_.getResult();
  EXPECT_GT(result->probed, 10u) << result->summary;
  EXPECT_GE(result->attempted, result->probed);
  EXPECT_GE(result->segments, result->probed);
  EXPECT_NE(result->summary.find("segments"), std::string::npos);
  EXPECT_TRUE(fs::exists(fs::path(g.results_dir) / "probe_attempts.csv"));
  std::ifstream json(fs::path(g.results_dir) / "summary.json");
  const std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"transport\": \"in_process\""), std::string::npos) << text;

  ros::WallDuration(0.5).sleep();  // the last feedback messages
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_FALSE(feedback.empty());
  bool saw_mapping = false, saw_probing = false;
  for (const auto& f : feedback) {
    saw_mapping |= f.stage == leaf_probe::RunJobFeedback::STAGE_MAPPING;
    if (f.stage == leaf_probe::RunJobFeedback::STAGE_PROBING) {
      saw_probing = true;
      EXPECT_EQ(f.plants, 4u);
      EXPECT_GE(f.plant, 1u);
      EXPECT_LE(f.plant, f.plants);
      EXPECT_GE(f.target, 1u);
      EXPECT_LE(f.target, f.targets);
    }
  }
  EXPECT_TRUE(saw_mapping);
  EXPECT_TRUE(saw_probing);
  EXPECT_LE(feedback.back().elapsed_s, kJobTimeoutS);

  // The same folder again without resume: refused, nothing overwritten.
  const size_t rows = rowsIn(fs::path(g.results_dir) / "probe_attempts.csv");
  client_.sendGoal(g);
  ASSERT_TRUE(client_.waitForResult(ros::Duration(kJobTimeoutS)));
  EXPECT_EQ(client_.getState(), actionlib::SimpleClientGoalState::ABORTED);
  EXPECT_NE(client_.getResult()->message.find("resume"), std::string::npos) << client_.getResult()->message;
  EXPECT_EQ(rowsIn(fs::path(g.results_dir) / "probe_attempts.csv"), rows);

  // Another probe on resume is another job: refused.
  leaf_probe::RunJobGoal other = g;
  other.resume = true;
  other.probe = "raman_15mm";
  client_.sendGoal(other);
  ASSERT_TRUE(client_.waitForResult(ros::Duration(kJobTimeoutS)));
  EXPECT_EQ(client_.getState(), actionlib::SimpleClientGoalState::ABORTED);
  EXPECT_NE(client_.getResult()->message.find("another job"), std::string::npos) << client_.getResult()->message;
  fs::remove_all(g.results_dir);
}

TEST_F(ProbeCoordinatorTest, CancelKeepsTheRowsAndResumeFinishes) {
  leaf_probe::RunJobGoal g = goal("cancel");
  fs::remove_all(g.results_dir);
  std::atomic<bool> probing{false};
  client_.sendGoal(g, Client::SimpleDoneCallback(), Client::SimpleActiveCallback(),
                   [&](const leaf_probe::RunJobFeedbackConstPtr& f) {
                     if (f->stage == leaf_probe::RunJobFeedback::STAGE_PROBING && f->attempted >= 2) probing = true;
                   });
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(kJobTimeoutS);
  while (!probing && ros::WallTime::now() < deadline && !client_.getState().isDone()) {
    ros::WallDuration(0.01).sleep();
  }
  ASSERT_TRUE(probing) << "the job never reached the probing stage";
  client_.cancelGoal();
  ASSERT_TRUE(client_.waitForResult(ros::Duration(kJobTimeoutS)));
  EXPECT_EQ(client_.getState(), actionlib::SimpleClientGoalState::PREEMPTED) << client_.getResult()->message;
  EXPECT_NE(client_.getResult()->message.find("cancelled"), std::string::npos) << client_.getResult()->message;
  const size_t kept = rowsIn(fs::path(g.results_dir) / "probe_attempts.csv");
  EXPECT_GE(kept, 2u) << "rows written before the cancel are kept";

  g.resume = true;
  client_.sendGoal(g);
  ASSERT_TRUE(client_.waitForResult(ros::Duration(kJobTimeoutS)));
  ASSERT_EQ(client_.getState(), actionlib::SimpleClientGoalState::SUCCEEDED) << client_.getResult()->message;
  EXPECT_GT(rowsIn(fs::path(g.results_dir) / "probe_attempts.csv"), kept);
  fs::remove_all(g.results_dir);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "probe_coordinator_itest");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
