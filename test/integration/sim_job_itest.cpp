// The probing job through the node suite: the run_job action drives ur_driver, kinect_mapper and sweep_assembler
// against the fake controller and the simulated sensors; the results folder says it ran over ROS and holds the rows.
#include <actionlib/client/simple_action_client.h>
#include <gtest/gtest.h>
#include <leaf_probe/RunJobAction.h>
#include <ros/ros.h>
#include <visualization_msgs/MarkerArray.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include "leaf_probe/probing/results_log.h"

namespace {

namespace fs = std::filesystem;
using Client = actionlib::SimpleActionClient<leaf_probe::RunJobAction>;
constexpr double kStartupTimeoutS = 120.0;  // wall: the coordinator may build the roadmap first
constexpr double kJobTimeoutS = 500.0;      // wall

std::string readFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

/// Loads the machine while the job runs (~busy_loops threads spinning at full speed): a lab PC with rviz open and a
/// second job. Lockstep simulated time must make the job slower, never different.
class BusyLoops {
 public:
  explicit BusyLoops(int n) {
    for (int i = 0; i < n; ++i) {
      threads_.emplace_back([this] {
        volatile double x = 1.0;
        while (!stop_) x = x * 1.0000001 + 1e-9;  // a spinning CPU, bounded by the test's lifetime
      });
    }
  }
  ~BusyLoops() {
    stop_ = true;
    for (auto& t : threads_) t.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

TEST(SimJob, RunsThroughTheNodeSuite) {
  int busy_loops = 0;
  double job_timeout_s = kJobTimeoutS;
  ros::NodeHandle pnh("~");
  pnh.param("busy_loops", busy_loops, 0);
  pnh.param("job_timeout_s", job_timeout_s, kJobTimeoutS);
  // What the scene holds (defaults: the mock-up): its plants, the segments the in-process job finds there, the
  // probes it makes at least and its true leaves over 10 cm^2.
  int plants = 4, min_segments = 38, min_probed = 8, true_leaves = 40;
  pnh.param("plants", plants, plants);
  pnh.param("min_segments", min_segments, min_segments);
  pnh.param("min_probed", min_probed, min_probed);
  pnh.param("true_leaves", true_leaves, true_leaves);
  BusyLoops load(busy_loops);
  // Simulated time: wait for the controller's /clock before any timeout is computed.
  const ros::WallTime clock_deadline = ros::WallTime::now() + ros::WallDuration(kStartupTimeoutS);
  while (ros::Time::now().isZero() && ros::WallTime::now() < clock_deadline) ros::WallDuration(0.01).sleep();
  ASSERT_FALSE(ros::Time::now().isZero()) << "no /clock: the fake controller did not start";
  Client client("run_job", true);
  const ros::WallTime server_deadline = ros::WallTime::now() + ros::WallDuration(kStartupTimeoutS);
  while (!client.isServerConnected() && ros::WallTime::now() < server_deadline) ros::WallDuration(0.05).sleep();
  ASSERT_TRUE(client.isServerConnected()) << "run_job did not appear: probe_coordinator did not start";

  // Named after this test node: sim_job, sim_job_load and sim_job_keyence may run at once (scripts/test).
  const fs::path dir = fs::temp_directory_path() / ("leaf_probe_" + ros::this_node::getName().substr(1));
  fs::remove_all(dir);
  leaf_probe::RunJobGoal goal;
  goal.results_dir = dir.string();
  goal.num_plants = static_cast<uint32_t>(plants);  // the user's count (k-means, job.yaml's method)
  size_t feedback = 0;
  // job_markers (probe_coordinator): published while the job runs, the last one holding every attempt.
  std::mutex markers_mutex;
  size_t marker_msgs_with_outcomes = 0, last_boxes = 0, last_outcomes = 0;
  ros::NodeHandle nh;
  ros::Subscriber markers = nh.subscribe<visualization_msgs::MarkerArray>(
      "job_markers", 5, [&](const visualization_msgs::MarkerArray::ConstPtr& msg) {
        std::lock_guard<std::mutex> lock(markers_mutex);
        last_boxes = last_outcomes = 0;
        for (const auto& m : msg->markers) {
          last_boxes += m.ns == "plant_boxes";
          if (m.ns == "outcomes") last_outcomes += m.points.size();
        }
        marker_msgs_with_outcomes += last_outcomes > 0;
      });
  client.sendGoal(goal, Client::SimpleDoneCallback(), Client::SimpleActiveCallback(),
                  [&](const leaf_probe::RunJobFeedbackConstPtr&) { ++feedback; });
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(job_timeout_s);
  while (!client.getState().isDone() && ros::WallTime::now() < deadline) ros::WallDuration(0.1).sleep();
  ASSERT_TRUE(client.getState().isDone()) << "the job did not finish within " << job_timeout_s << " s";
  ASSERT_EQ(client.getState(), actionlib::SimpleClientGoalState::SUCCEEDED) << client.getResult()->message;
  const auto result = client.getResult();
  EXPECT_GE(result->probed, static_cast<uint32_t>(min_probed)) << result->summary;
  // No line was lost, whatever the load (lockstep time): the node suite sees the mock-up's ~41 segments, as the
  // in-process job does. A warning of the scan may only be a geometric gap of a few mm that no line crossed (0 lines
  // missing; lost lines left ~200 mm a plant before lockstep); the only other warning allowed is a last retreat
  // from which the small test roadmap does not connect home (seen in 2 of 6 loaded runs; the arm stays, reported).
  EXPECT_GE(result->segments, static_cast<uint32_t>(min_segments)) << result->summary;
  for (const std::string& w : result->warnings) {
    if (w.rfind("no path back home", 0) == 0) continue;
    ASSERT_EQ(w.rfind("scan: plant ", 0), 0u) << w;
    const size_t missing = w.find(" lines missing");
    if (missing != std::string::npos) {
      EXPECT_NE(w.find("(0 lines missing"), std::string::npos) << "a sweep lost lines: " << w;
    }
  }
  const std::string unobserved = readFile(dir / "summary.json");
  for (size_t at = unobserved.find("\"length_m\": "); at != std::string::npos;
       at = unobserved.find("\"length_m\": ", at + 1)) {
    EXPECT_LT(std::stod(unobserved.substr(at + 12)), 0.02) << "a plant's unobserved length: " << unobserved;
  }
  EXPECT_GE(result->attempted, result->probed);
  EXPECT_GT(feedback, 10u);
  {
    ros::WallDuration(1.0).sleep();  // the last job_markers went out before the result; let it arrive
    std::lock_guard<std::mutex> lock(markers_mutex);
    EXPECT_GT(marker_msgs_with_outcomes, 1u) << "job_markers were not updated during probing";
    EXPECT_EQ(last_boxes, static_cast<size_t>(plants)) << "plant boxes of the scene in job_markers";
    EXPECT_EQ(last_outcomes, result->attempted) << "one outcome marker point per attempt";
  }

  const std::string json = readFile(dir / "summary.json");
  EXPECT_NE(json.find("\"transport\": \"ros\""), std::string::npos) << json;
  // sim_auditor followed the true arm through the true scene: no executed path may touch it.
  EXPECT_NE(json.find("\"colliding_paths\": 0,"), std::string::npos) << result->summary;
  EXPECT_EQ(result->colliding_paths, 0u);
  EXPECT_EQ(json.find("\"degraded\": false") != std::string::npos, result->warnings.empty()) << json;
  // The world's error sources in force over ROS: the fake controller's encoders (config/sim.yaml: 2e-5 rad noise).
  EXPECT_NE(json.find("\"encoder_noise_rad\": 2e-05"), std::string::npos) << json;
  EXPECT_NE(json.find("\"controller\": \"fake_ur_controller"), std::string::npos) << json;
  // The leaf coverage is scored over ROS as in process (sim_coordinator's true scene): the mock-up has 48 true leaves
  // over 10 cm^2, most with a candidate, and what was probed among them.
  const nlohmann::json summary = nlohmann::json::parse(json);
  ASSERT_TRUE(summary.contains("leaf_coverage")) << json;
  const nlohmann::json& coverage = summary["leaf_coverage"];
  EXPECT_GE(coverage["leaves"].get<int>(), true_leaves) << coverage.dump();
  EXPECT_GT(coverage["leaves_with_candidate"].get<int>(), coverage["leaves"].get<int>() / 2) << coverage.dump();
  EXPECT_GT(coverage["leaves_probed"].get<int>(), 0) << coverage.dump();
  EXPECT_LE(coverage["leaves_probed"].get<int>(), static_cast<int>(result->probed)) << coverage.dump();
  EXPECT_GT(coverage["leaf_area_seen_m2"].get<double>(), 0.5 * coverage["leaf_area_m2"].get<double>())
      << coverage.dump();
  const std::string csv = readFile(dir / "probe_attempts.csv");
  EXPECT_EQ(static_cast<size_t>(std::count(csv.begin(), csv.end(), '\n')), result->attempted + 1) << "header + rows";
  // Every probe says which true leaf the simulated instrument read (sim_auditor's score), as in process.
  auto rows = leaf_probe::ResultsLog::readCsv((dir / "probe_attempts.csv").string());
  ASSERT_TRUE(rows.ok()) << rows.error();
  double error_sum_m = 0.0;
  size_t scored = 0;
  for (const leaf_probe::ProbeAttempt& row : *rows) {
    if (row.outcome != leaf_probe::ProbeOutcome::kProbed) continue;
    EXPECT_FALSE(row.true_leaf.empty()) << "plant " << row.plant_id << " segment " << row.segment_id
                                        << ": probed, but no true leaf under the true tip";
    if (row.position_error_m) {
      error_sum_m += *row.position_error_m;
      ++scored;
    }
  }
  // The probes land where the pipeline believes the leaves are (issue 22's figure for a driver stamping on arrival:
  // a mean of 0.5 mm at most; our own profilometer's stamps give ~0.04 mm).
  ASSERT_GT(scored, 0u) << "no probe was scored";
  EXPECT_LE(error_sum_m / scored, 0.5e-3) << "mean probing position error over " << scored << " probes";
  EXPECT_TRUE(fs::exists(dir / "chamber_map.pcd"));
  EXPECT_TRUE(fs::exists(dir / "chamber_map.bt"));  // the mapper's OctoMap came over ROS and was read
  EXPECT_TRUE(fs::exists(dir / "job.log"));
  size_t scans = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    scans += name.rfind("plant_", 0) == 0 && name.find("_scan.pcd") != std::string::npos;
  }
  EXPECT_EQ(scans, static_cast<size_t>(plants)) << "one profilometer scan per plant of the scene";
  if (::testing::Test::HasFailure()) {
    std::cout << "the job's results are kept in " << dir << std::endl;
  } else {
    fs::remove_all(dir);
  }
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_job_itest");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
