// probe_coordinator: run_job runs the simulated job end to end, reports progress, never overwrites results.
#include <gtest/gtest.h>
#include <leaf_probe/JobProgress.h>
#include <leaf_probe/RunJob.h>
#include <ros/ros.h>

#include <filesystem>

namespace {

constexpr double kStartupTimeoutS = 30.0;

TEST(ProbeCoordinator, RunsTheSimulatedJobAndReportsProgress) {
  ros::NodeHandle nh;
  std::vector<leaf_probe::JobProgress> progress;
  ros::Subscriber sub = nh.subscribe<leaf_probe::JobProgress>(
      "probe_coordinator/progress", 1000, [&](const leaf_probe::JobProgress::ConstPtr& m) { progress.push_back(*m); });
  ros::AsyncSpinner spinner(1);
  spinner.start();
  ASSERT_TRUE(ros::service::waitForService("run_job", ros::Duration(kStartupTimeoutS)))
      << "run_job did not appear: probe_coordinator did not start";
  const std::string dir = (std::filesystem::temp_directory_path() / "leaf_probe_coordinator_itest").string();
  std::filesystem::remove_all(dir);

  leaf_probe::RunJob job;
  job.request.num_plants = 4;
  job.request.probe = "raman_6mm";
  job.request.results_dir = dir;
  ASSERT_TRUE(ros::service::call("run_job", job));
  EXPECT_TRUE(job.response.success) << job.response.message;
  EXPECT_GT(job.response.probed, 10u) << job.response.message;
  EXPECT_GE(job.response.attempted, job.response.probed);
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(dir) / "probe_attempts.csv"));
  ros::WallDuration(0.5).sleep();  // let the last progress messages arrive
  ASSERT_FALSE(progress.empty());
  bool saw_mapping = false, saw_probe = false;
  for (const auto& p : progress) {
    saw_mapping |= p.stage == "mapping";
    if (p.stage == "probing") {
      // One message per leaf segment: segment k of N.
      saw_probe = true;
      EXPECT_GT(p.total, 0u) << p.message;
      EXPECT_GE(p.done, 1u) << p.message;
      EXPECT_LE(p.done, p.total) << p.message;
    }
  }
  EXPECT_TRUE(saw_mapping);
  EXPECT_TRUE(saw_probe);

  leaf_probe::RunJob again = job;
  ASSERT_TRUE(ros::service::call("run_job", again));
  EXPECT_FALSE(again.response.success);
  EXPECT_NE(again.response.message.find("resume"), std::string::npos) << again.response.message;
  std::filesystem::remove_all(dir);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "probe_coordinator_itest");
  return RUN_ALL_TESTS();
}
