// results_viewer shows a results folder: job_markers latched with the counts per namespace the folder gives and the
// outcomes in the report's colours, chamber_cloud, joint_states at home; a truncated CSV and a missing file are
// warnings and the rest is shown.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/PointCloud2.h>
#include <signal.h>
#include <std_msgs/String.h>
#include <sys/wait.h>
#include <unistd.h>
#include <visualization_msgs/MarkerArray.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "../support/synthetic_results_folder.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/probing/job_markers.h"
#include "leaf_probe/robot/robot_config.h"
#include "spin_until.h"

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;
constexpr double kStartupTimeoutS = 30.0;

/// The viewer as its own process, stopped by its pid.
class Viewer {
 public:
  explicit Viewer(const std::string& dir) {
    pid_ = fork();
    if (pid_ == 0) {
      // Beside this test's executable (devel/lib/leaf_probe), as rostest finds both.
      const std::string exe = (fs::read_symlink("/proc/self/exe").parent_path() / "results_viewer").string();
      execl(exe.c_str(), exe.c_str(), ("_dir:=" + dir).c_str(), "__name:=results_viewer", nullptr);
      _exit(127);
    }
  }
  ~Viewer() {
    if (pid_ <= 0) return;
    kill(pid_, SIGINT);
    int status = 0;
    waitpid(pid_, &status, 0);
  }

 private:
  pid_t pid_ = -1;
};

struct Received {
  visualization_msgs::MarkerArray markers;
  int marker_msgs = 0;
  size_t cloud_points = 0;
  std::string summary;
  std::vector<double> joints;

  std::map<std::string, std::vector<visualization_msgs::Marker>> byNamespace() const {
    std::map<std::string, std::vector<visualization_msgs::Marker>> out;
    for (const auto& m : markers.markers) {
      if (m.action == visualization_msgs::Marker::ADD) out[m.ns].push_back(m);
    }
    return out;
  }
};

class ResultsViewerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("results_viewer_itest_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    ASSERT_TRUE(test::writeSyntheticResults(dir_.string()).ok());
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// Runs a viewer on the folder and collects what it publishes (fresh subscriptions: latched messages of the
  /// viewer that runs now).
  Received view() {
    Received r;
    Viewer viewer(dir_.string());
    ros::NodeHandle nh;
    auto markers = nh.subscribe<visualization_msgs::MarkerArray>(
        "job_markers", 1, [&](const visualization_msgs::MarkerArray::ConstPtr& m) {
          r.markers = *m;
          ++r.marker_msgs;
        });
    auto cloud = nh.subscribe<sensor_msgs::PointCloud2>(
        "chamber_cloud", 1,
        [&](const sensor_msgs::PointCloud2::ConstPtr& c) { r.cloud_points = c->width * c->height; });
    auto summary = nh.subscribe<std_msgs::String>("results_viewer/summary", 1,
                                                  [&](const std_msgs::String::ConstPtr& s) { r.summary = s->data; });
    auto joints = nh.subscribe<sensor_msgs::JointState>(
        "joint_states", 1, [&](const sensor_msgs::JointState::ConstPtr& j) { r.joints = j->position; });
    EXPECT_TRUE(
        spinUntil([&] { return r.marker_msgs > 0 && !r.summary.empty() && !r.joints.empty(); }, kStartupTimeoutS))
        << "results_viewer published nothing";
    spinUntil([&] { return r.cloud_points > 0; }, 2.0);
    return r;
  }

  fs::path dir_;
};

void expectColour(const std_msgs::ColorRGBA& c, const Rgba& expected, const std::string& what) {
  EXPECT_NEAR(c.r, expected.r, 1e-6) << what;
  EXPECT_NEAR(c.g, expected.g, 1e-6) << what;
  EXPECT_NEAR(c.b, expected.b, 1e-6) << what;
}

TEST_F(ResultsViewerTest, ShowsTheFolderThenAFolderWithBadFiles) {
  {
    const Received r = view();
    ASSERT_GT(r.marker_msgs, 0);
    EXPECT_NE(r.summary.find("2 plants, 8 candidates, 5 attempts, 100 map points, 0 warnings"), std::string::npos)
        << r.summary;
    EXPECT_EQ(r.markers.markers.front().action, visualization_msgs::Marker::DELETEALL);
    auto ns = r.byNamespace();
    EXPECT_EQ(ns[job_markers::kPlantBoxes].size(), 2u);
    EXPECT_EQ(ns[job_markers::kPlantLabels].size(), 2u);
    EXPECT_EQ(ns[job_markers::kSegments].size(), 2u);
    EXPECT_EQ(ns[job_markers::kCandidates].size(), 2u);
    EXPECT_EQ(ns[job_markers::kCandidateNormals].size(), 2u);
    ASSERT_EQ(ns[job_markers::kOutcomes].size(), 4u) << "probed, unreachable, no_path, skipped";
    std::map<int, size_t> per_outcome;
    for (const auto& m : ns[job_markers::kOutcomes]) {
      const auto outcome = static_cast<ProbeOutcome>(m.id);
      expectColour(m.color, outcomeColour(outcome), toString(outcome));
      EXPECT_EQ(m.type, visualization_msgs::Marker::SPHERE_LIST);
      per_outcome[m.id] = m.points.size();
    }
    EXPECT_EQ(per_outcome[static_cast<int>(ProbeOutcome::kProbed)], 2u);
    EXPECT_EQ(per_outcome[static_cast<int>(ProbeOutcome::kUnreachable)], 1u);
    EXPECT_EQ(per_outcome[static_cast<int>(ProbeOutcome::kSkipped)], 1u);
    EXPECT_EQ(per_outcome[static_cast<int>(ProbeOutcome::kNoPath)], 1u);
    ASSERT_EQ(ns[job_markers::kProbePoses].size(), 1u);
    EXPECT_EQ(ns[job_markers::kProbePoses][0].points.size(), 6u) << "three rows with a joint goal";
    ASSERT_EQ(ns[job_markers::kApproaches].size(), 1u);
    EXPECT_EQ(ns[job_markers::kApproaches][0].points.size(), 8u) << "every row but the skipped one";
    EXPECT_EQ(ns.count(job_markers::kCurrentPath), 0u) << "a finished job has no path in execution";
    // Segments in the shared palette, rejected points in the report's red.
    for (const auto& m : ns[job_markers::kSegments]) {
      ASSERT_EQ(m.colors.size(), m.points.size());
      EXPECT_EQ(m.points.size(), m.id == 0 ? 35u : 10u);
      expectColour(m.colors.front(), distinctColour(0), "segment 0 of plant " + std::to_string(m.id));
      if (m.id == 0) {
        expectColour(m.colors[10], distinctColour(1), "segment 1 of plant 0");
        expectColour(m.colors.back(), rejectedColour(), "rejected point");
      }
    }
    EXPECT_EQ(r.cloud_points, 100u);
    auto robot = loadRobotConfigFile(configDir() + "/robot.yaml");
    ASSERT_TRUE(robot.ok());
    ASSERT_EQ(r.joints.size(), 6u);
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(r.joints[j], robot->home_rad[j], 1e-9) << "joint " << j;
  }
  // The last row cut short, candidates.csv gone: two warnings; the other rows and plants still shown.
  {
    const std::string csv = (dir_ / "probe_attempts.csv").string();
    fs::resize_file(csv, fs::file_size(csv) - 30);
    fs::remove(dir_ / "candidates.csv");
    const Received r = view();
    ASSERT_GT(r.marker_msgs, 0);
    EXPECT_NE(r.summary.find("2 plants, 0 candidates, 4 attempts, 100 map points, 2 warnings"), std::string::npos)
        << r.summary;
    EXPECT_NE(r.summary.find("row cut short"), std::string::npos) << r.summary;
    EXPECT_NE(r.summary.find("candidates.csv: missing"), std::string::npos) << r.summary;
    auto ns = r.byNamespace();
    EXPECT_EQ(ns[job_markers::kPlantBoxes].size(), 2u);
    EXPECT_EQ(ns[job_markers::kSegments].size(), 2u);
    EXPECT_EQ(ns.count(job_markers::kCandidates), 0u);
    size_t outcomes = 0;
    for (const auto& m : ns[job_markers::kOutcomes]) outcomes += m.points.size();
    EXPECT_EQ(outcomes, 4u);
  }
}

}  // namespace
}  // namespace leaf_probe

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "results_viewer_itest");
  return RUN_ALL_TESTS();
}
