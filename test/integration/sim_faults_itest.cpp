// Faults during a reduced job through the whole node suite (sim.launch with one plant, see sim_faults_*.test): a
// pipeline node dying mid-job, the planner node dying while scanning, a protective stop as probing starts, a silent
// Kinect while mapping, the robot's controller lost (a power loss) between two attempts. Each must end the
// job with an error that names the cause, keep every row written, leave the arm standing, and leave the coordinator
// ready for the next goal. One test per .test file (--gtest_filter).
#include <actionlib/client/simple_action_client.h>
#include <gtest/gtest.h>
#include <leaf_probe/RunJobAction.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <signal.h>
#include <std_srvs/SetBool.h>
#include <std_srvs/Trigger.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include "leaf_probe/common/types.h"

namespace {

namespace fs = std::filesystem;
using Client = actionlib::SimpleActionClient<leaf_probe::RunJobAction>;
using State = actionlib::SimpleClientGoalState;
using Feedback = leaf_probe::RunJobFeedback;
constexpr double kStartupTimeoutS = 120.0;  // wall: the coordinator may build the roadmap first
constexpr double kStageTimeoutS = 200.0;    // wall
constexpr double kJobTimeoutS = 300.0;      // wall
constexpr double kLostTimeoutS = 20.0;      // wall: a lost robot ends the job within this, not at a job timeout
constexpr double kStandstillSimS = 1.0;     // how long (sim time) the arm must stand still after a failed job
constexpr double kStandstillRad = 1e-6;

std::string readFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

size_t rowsOf(const std::string& csv) {
  const size_t lines = static_cast<size_t>(std::count(csv.begin(), csv.end(), '\n'));
  return lines > 0 ? lines - 1 : 0;  // the header
}

/// The process id of a node, from its own XML-RPC server (as `rosnode info` asks it).
int pidOf(const std::string& node) {
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  args[1] = node;
  if (!ros::master::execute("lookupNode", args, result, payload, true)) return -1;
  const std::string uri = payload;
  // http://host:port/
  const size_t host_begin = uri.find("//") + 2;
  const size_t port_begin = uri.find(':', host_begin) + 1;
  const std::string host = uri.substr(host_begin, port_begin - 1 - host_begin);
  const int port = std::stoi(uri.substr(port_begin));
  XmlRpc::XmlRpcClient client(host.c_str(), port, "/");
  XmlRpc::XmlRpcValue call, answer;
  call[0] = ros::this_node::getName();
  if (!client.execute("getPid", call, answer) || answer.getType() != XmlRpc::XmlRpcValue::TypeArray) return -1;
  return static_cast<int>(answer[2]);
}

class SimFaults : public testing::Test {
 protected:
  void SetUp() override {
    const ros::WallTime clock_deadline = ros::WallTime::now() + ros::WallDuration(kStartupTimeoutS);
    while (ros::Time::now().isZero() && ros::WallTime::now() < clock_deadline) ros::WallDuration(0.01).sleep();
    ASSERT_FALSE(ros::Time::now().isZero()) << "no /clock: the fake controller did not start";
    truth_sub_ = nh_.subscribe("/fake_ur_controller/joint_states", 200, &SimFaults::onTruth, this);
    client_ = std::make_unique<Client>("run_job", true);
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(kStartupTimeoutS);
    while (!client_->isServerConnected() && ros::WallTime::now() < deadline) ros::WallDuration(0.05).sleep();
    ASSERT_TRUE(client_->isServerConnected()) << "run_job did not appear: probe_coordinator did not start";
  }

  void TearDown() override {
    // The spinner threads must not call into members the fixture's destructor frees (an abort at exit otherwise).
    truth_sub_.shutdown();
    client_.reset();
  }

  void onTruth(const sensor_msgs::JointState::ConstPtr& msg) {
    if (msg->position.size() < static_cast<size_t>(leaf_probe::kNumJoints)) return;
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<double> q(msg->position.begin(), msg->position.begin() + leaf_probe::kNumJoints);
    if (!last_q_.empty()) {
      double step = 0.0;
      for (size_t j = 0; j < q.size(); ++j) step = std::max(step, std::abs(q[j] - last_q_[j]));
      if (step > kStandstillRad) last_motion_ = msg->header.stamp;
    }
    last_q_ = q;
    last_truth_ = msg->header.stamp;
  }

  void send(const fs::path& dir, bool resume) {
    leaf_probe::RunJobGoal goal;
    goal.results_dir = dir.string();
    goal.num_plants = 1;
    goal.resume = resume;
    stage_ = Feedback::STAGE_STARTING;
    attempted_ = 0;
    client_->sendGoal(goal, Client::SimpleDoneCallback(), Client::SimpleActiveCallback(),
                      [this](const leaf_probe::RunJobFeedbackConstPtr& f) {
                        stage_ = f->stage;
                        attempted_ = f->attempted;
                      });
  }

  /// Waits (wall) until `done()` or the job ends; returns whether `done()` held.
  template <typename Pred>
  bool waitFor(Pred done, double timeout_s) {
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(timeout_s);
    while (ros::ok() && ros::WallTime::now() < deadline) {
      if (done()) return true;
      if (client_->getState().isDone()) return done();
      ros::WallDuration(0.02).sleep();
    }
    return false;
  }

  State finish(double timeout_s = kJobTimeoutS) {
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(timeout_s);
    while (!client_->getState().isDone() && ros::WallTime::now() < deadline) ros::WallDuration(0.05).sleep();
    return client_->getState();
  }

  std::string message() const { return client_->getResult() ? client_->getResult()->message : "(no result)"; }

  /// The true arm (the fake controller's joints, not the driver's report) has not moved for kStandstillSimS of
  /// simulated time, observed from now on.
  void expectArmStandsStill() {
    const ros::Time from = ros::Time::now();
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(30.0);
    while (ros::WallTime::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if ((last_truth_ - from).toSec() > kStandstillSimS) break;
      }
      ros::WallDuration(0.02).sleep();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    ASSERT_GT((last_truth_ - from).toSec(), kStandstillSimS) << "no true joint states";
    EXPECT_LT(last_motion_, from) << "the arm moved after the job had ended (last motion " << last_motion_.toSec()
                                  << " s, job ended " << from.toSec() << " s)";
  }

  /// The coordinator accepts a goal again: a resume of the failed job is not rejected and ends by itself.
  State resumeAndFinish(const fs::path& dir) {
    send(dir, true);
    const State state = finish();
    EXPECT_NE(state, State::REJECTED) << "the coordinator refused the next goal: " << message();
    return state;
  }

  ros::NodeHandle nh_;
  ros::Subscriber truth_sub_;
  std::unique_ptr<Client> client_;
  std::atomic<uint8_t> stage_{Feedback::STAGE_STARTING};
  std::atomic<uint32_t> attempted_{0};
  std::mutex mutex_;
  std::vector<double> last_q_;
  ros::Time last_truth_, last_motion_;
};

TEST_F(SimFaults, NodeDyingMidJob) {
  const fs::path dir = fs::temp_directory_path() / "leaf_probe_fault_node";
  fs::remove_all(dir);
  send(dir, false);
  ASSERT_TRUE(waitFor([&] { return stage_ == Feedback::STAGE_SCANNING; }, kStageTimeoutS))
      << "the job never reached the scanning stage: " << message();
  const int pid = pidOf("/sweep_assembler");
  ASSERT_GT(pid, 0) << "no pid for /sweep_assembler";
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  EXPECT_EQ(finish(), State::ABORTED) << message();
  EXPECT_NE(message().find("/assemble_sweep"), std::string::npos) << message();
  EXPECT_NE(message().find("node"), std::string::npos) << message();
  // Nothing was probed before the scans: the log holds its header and no row; job.log says why it stopped.
  const std::string csv = readFile(dir / "probe_attempts.csv");
  EXPECT_FALSE(csv.empty());
  EXPECT_EQ(rowsOf(csv), 0u);
  EXPECT_NE(readFile(dir / "job.log").find("/assemble_sweep"), std::string::npos);
  expectArmStandsStill();
  // The next goal is taken and fails at once, naming what is missing; the rows stay as they were.
  EXPECT_EQ(resumeAndFinish(dir), State::ABORTED);
  EXPECT_NE(message().find("/assemble_sweep"), std::string::npos) << message();
  EXPECT_EQ(readFile(dir / "probe_attempts.csv"), csv);
  fs::remove_all(dir);
}

TEST_F(SimFaults, ProtectiveStopWhileProbing) {
  const fs::path dir = fs::temp_directory_path() / "leaf_probe_fault_stop";
  fs::remove_all(dir);
  send(dir, false);
  // The stop comes as probing starts: the attempt under way (or the next) fails and is recorded.
  ASSERT_TRUE(waitFor([&] { return stage_ == Feedback::STAGE_PROBING; }, kStageTimeoutS))
      << "the job never reached the probing stage: " << message();
  std_srvs::Trigger stop;
  ASSERT_TRUE(ros::service::call("/fake_ur_controller/inject_protective_stop", stop));
  EXPECT_EQ(finish(), State::ABORTED) << message();
  const std::string text = message();
  EXPECT_NE(text.find("protective stop"), std::string::npos) << text;
  EXPECT_NE(text.find("unlock_protective_stop"), std::string::npos) << "the user is told what to do: " << text;
  EXPECT_NE(text.find("resume"), std::string::npos) << text;
  const std::string csv = readFile(dir / "probe_attempts.csv");
  const size_t rows = rowsOf(csv);
  EXPECT_GE(rows, 1u) << "the attempt the stop ended is recorded";
  expectArmStandsStill();

  // The operator clears the stop; the resumed job goes on from the rows recorded and finishes.
  std_srvs::Trigger unlock;
  ASSERT_TRUE(ros::service::call("unlock_protective_stop", unlock)) << "no unlock service";
  EXPECT_TRUE(unlock.response.success) << unlock.response.message;
  EXPECT_EQ(resumeAndFinish(dir), State::SUCCEEDED) << message();
  const std::string after = readFile(dir / "probe_attempts.csv");
  EXPECT_EQ(after.compare(0, csv.size(), csv), 0) << "the earlier rows are kept unchanged";
  ASSERT_TRUE(client_->getResult());
  EXPECT_EQ(rowsOf(after), client_->getResult()->attempted);
  EXPECT_GE(rowsOf(after), rows);
  fs::remove_all(dir);
}

TEST_F(SimFaults, PlannerDyingWhileScanning) {
  const fs::path dir = fs::temp_directory_path() / "leaf_probe_fault_planner";
  fs::remove_all(dir);
  send(dir, false);
  // The planner node goes away while the plant is swept: the next query (the next sweep start, a probing pose or the
  // way home, whichever comes first) must stop the job, not count as a verdict about that move.
  ASSERT_TRUE(waitFor([&] { return stage_ == Feedback::STAGE_SCANNING; }, kStageTimeoutS))
      << "the job never reached the scanning stage: " << message();
  const int pid = pidOf("/prmce_planner");
  ASSERT_GT(pid, 0) << "no pid for /prmce_planner";
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  EXPECT_EQ(finish(), State::ABORTED) << message();
  const std::string text = message();
  EXPECT_NE(text.find("planner unavailable"), std::string::npos) << text;
  EXPECT_NE(text.find("prmce_planner"), std::string::npos) << "the missing node is named: " << text;
  EXPECT_NE(text.find("resume"), std::string::npos) << text;
  const std::string csv = readFile(dir / "probe_attempts.csv");
  for (const char* unplannable : {"unavailable", "is not available", "did not answer"}) {
    EXPECT_EQ(csv.find(unplannable), std::string::npos) << "a target was recorded as failed for the dead planner";
  }
  expectArmStandsStill();
  // (A resume now would wait services_timeout_s for a planner to appear again, as after start-up.)
  fs::remove_all(dir);
}

TEST_F(SimFaults, SilentKinectWhileMapping) {
  const fs::path dir = fs::temp_directory_path() / "leaf_probe_fault_kinect";
  fs::remove_all(dir);
  send(dir, false);
  ASSERT_TRUE(waitFor([&] { return stage_ == Feedback::STAGE_MAPPING; }, kStageTimeoutS)) << message();
  std_srvs::SetBool pause;
  pause.request.data = true;
  ASSERT_TRUE(ros::service::call("/sim_kinect/pause", pause));
  EXPECT_EQ(finish(), State::ABORTED) << message();
  EXPECT_NE(message().find("/kinect2/sd/image_depth_rect"), std::string::npos) << message();
  EXPECT_EQ(stage_, Feedback::STAGE_MAPPING) << "the job went past mapping without a map";
  EXPECT_EQ(rowsOf(readFile(dir / "probe_attempts.csv")), 0u);
  expectArmStandsStill();
  fs::remove_all(dir);
}

TEST_F(SimFaults, ControllerLostBetweenAttempts) {
  // A power loss: the controller process dies (SIGKILL), its sockets close, and the simulation's clock (/clock)
  // stops with it, so nothing may wait in ROS time. Killed as the first attempt's row is written: the job is then
  // between two moves (planning the next one, or already on its way).
  const fs::path dir = fs::temp_directory_path() / "leaf_probe_fault_controller";
  fs::remove_all(dir);
  send(dir, false);
  ASSERT_TRUE(waitFor([&] { return attempted_ >= 1; }, kStageTimeoutS)) << message();
  const int pid = pidOf("/fake_ur_controller");
  ASSERT_GT(pid, 0) << "no pid for /fake_ur_controller";
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  const State lost = finish(kLostTimeoutS);
  ASSERT_TRUE(lost.isDone()) << "the job still runs " << kLostTimeoutS << " s after the robot was lost";
  EXPECT_EQ(lost, State::ABORTED) << message();
  EXPECT_NE(message().find("robot connection lost"), std::string::npos) << message();
  EXPECT_NE(message().find("resume"), std::string::npos) << "the user is told what to do: " << message();
  const std::string csv = readFile(dir / "probe_attempts.csv");
  EXPECT_GE(rowsOf(csv), 1u) << "the rows written before the loss are kept";
  if (csv.find("execution_failed") != std::string::npos) {
    EXPECT_NE(csv.find("robot connection lost"), std::string::npos) << "a cut attempt names the cause:\n" << csv;
  }
  // The coordinator takes the next goal and refuses to move a robot it cannot see, at once and saying why.
  send(dir, true);
  const State refused = finish(kLostTimeoutS);
  ASSERT_TRUE(refused.isDone()) << "a job without a robot still runs after " << kLostTimeoutS << " s";
  EXPECT_EQ(refused, State::ABORTED) << message();
  EXPECT_NE(message().find("robot connection lost"), std::string::npos) << message();
  EXPECT_EQ(readFile(dir / "probe_attempts.csv").compare(0, csv.size(), csv), 0) << "the earlier rows are unchanged";
  fs::remove_all(dir);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sim_faults_itest");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
