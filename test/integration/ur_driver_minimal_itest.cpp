// ur_driver against a second, minimal controller written here from the documented formats (no fake_ur code): it
// serves the real-time packets of controller software 3.0/3.1 (1044 bytes, no program state) and moves to the
// movej targets of the programs it receives. Before that it serves garbage, which must never crash the driver.
#include <actionlib/client/simple_action_client.h>
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <leaf_probe/ExecutePathAction.h>
#include <leaf_probe/RobotStatus.h>
#include <netinet/in.h>
#include <poll.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <std_srvs/Trigger.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <deque>
#include <iostream>
#include <mutex>
#include <random>
#include <regex>
#include <thread>

#include "spin_until.h"

namespace {

using leaf_probe::spinUntil;
using Client = actionlib::SimpleActionClient<leaf_probe::ExecutePathAction>;
using Result = leaf_probe::ExecutePathResult;

int listenOn(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 || ::listen(fd, 4) != 0) return -1;
  return fd;
}

void putBigEndian(std::vector<uint8_t>& b, size_t at, double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, 8);
  for (int i = 0; i < 8; ++i) b[at + i] = static_cast<uint8_t>(bits >> (56 - 8 * i));
}

/// The minimal controller. Real-time: 125 Hz, 1044-byte packets (time 4, q target 12, q actual 252, qd actual
/// 300, robot mode 756, safety mode 812, speed scaling 940). URScript: every movej target, in order, at 1 rad/s.
class MinimalController {
 public:
  MinimalController() {
    realtime_fd_ = listenOn(31203);
    script_fd_ = listenOn(31202);
    q_ = {0.3, -1.9, 1.8, -1.4, -1.57, 0.1};
    realtime_thread_ = std::thread([this] { serveRealtime(); });
    script_thread_ = std::thread([this] { serveScripts(); });
  }
  ~MinimalController() {
    running_ = false;
    realtime_thread_.join();
    script_thread_.join();
    ::close(realtime_fd_);
    ::close(script_fd_);
  }
  bool listening() const { return realtime_fd_ >= 0 && script_fd_ >= 0; }
  void serveValid() { valid_ = true; }
  int garbageConnections() const { return garbage_connections_; }
  std::vector<std::string> programs() {
    std::lock_guard<std::mutex> lock(mutex_);
    return programs_;
  }
  std::vector<double> joints() {
    std::lock_guard<std::mutex> lock(mutex_);
    return q_;
  }

 private:
  std::vector<uint8_t> packet(double t) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<uint8_t> b(1044, 0);
    b[2] = 1044 >> 8;
    b[3] = 1044 & 0xff;
    putBigEndian(b, 4, t);
    for (int j = 0; j < 6; ++j) {
      putBigEndian(b, 12 + 8 * j, q_[j]);
      putBigEndian(b, 252 + 8 * j, q_[j]);
      putBigEndian(b, 300 + 8 * j, qd_[j]);
    }
    putBigEndian(b, 756, 7.0);  // RUNNING
    putBigEndian(b, 812, 1.0);  // NORMAL
    putBigEndian(b, 940, 1.0);
    return b;
  }

  void step(double dt) {
    std::lock_guard<std::mutex> lock(mutex_);
    qd_.assign(6, 0.0);
    if (targets_.empty()) return;
    const std::vector<double>& target = targets_.front();
    double lead = 0;
    for (int j = 0; j < 6; ++j) lead = std::max(lead, std::abs(target[j] - q_[j]));
    const double s = lead <= kSpeed * dt ? 1.0 : kSpeed * dt / lead;
    for (int j = 0; j < 6; ++j) {
      const double d = s * (target[j] - q_[j]);
      qd_[j] = s < 1.0 ? d / dt : 0.0;
      q_[j] += d;
    }
    if (s >= 1.0) targets_.pop_front();
  }

  /// Garbage of four kinds, in turn: random bytes, a random length header, a packet cut short, valid-length
  /// packets with random (often NaN) bodies; each on its own connection, closed after a burst.
  void sendGarbage(int fd, std::mt19937& rng) {
    const int kind = garbage_connections_ % 4;
    std::vector<uint8_t> bytes;
    if (kind == 0) {
      bytes.resize(1 + rng() % 4000);
      for (auto& x : bytes) x = static_cast<uint8_t>(rng());
    } else if (kind == 1) {
      bytes = packet(0.0);
      const uint32_t n = rng();
      for (int i = 0; i < 4; ++i) bytes[i] = static_cast<uint8_t>(n >> (24 - 8 * i));
    } else if (kind == 2) {
      bytes = packet(0.0);
      bytes.resize(rng() % bytes.size());
    } else {
      for (int k = 0; k < 20; ++k) {
        auto b = packet(0.0);
        for (size_t i = 4; i < b.size(); ++i) b[i] = static_cast<uint8_t>(rng());
        bytes.insert(bytes.end(), b.begin(), b.end());
      }
    }
    ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    ++garbage_connections_;
  }

  void serveRealtime() {
    std::mt19937 rng(2024);
    while (running_) {
      pollfd pfd{realtime_fd_, POLLIN, 0};
      if (::poll(&pfd, 1, 20) <= 0) continue;
      const int fd = ::accept(realtime_fd_, nullptr, nullptr);
      if (fd < 0) continue;
      if (!valid_) {
        sendGarbage(fd, rng);
        ::close(fd);
        continue;
      }
      const auto start = std::chrono::steady_clock::now();
      auto next = start;
      while (running_) {
        next += std::chrono::microseconds(8000);
        std::this_thread::sleep_until(next);  // the controller's 125 Hz clock
        step(0.008);
        const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        const auto b = packet(t);
        if (::send(fd, b.data(), b.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(b.size())) break;
      }
      ::close(fd);
    }
  }

  void serveScripts() {
    const std::regex movej(R"(movej\(\[([^\]]*)\])");
    while (running_) {
      pollfd pfd{script_fd_, POLLIN, 0};
      if (::poll(&pfd, 1, 20) <= 0) continue;
      const int fd = ::accept(script_fd_, nullptr, nullptr);
      if (fd < 0) continue;
      std::string text;
      char chunk[4096];
      while (true) {
        pollfd cp{fd, POLLIN, 0};
        if (::poll(&cp, 1, 1000) <= 0) break;
        const ssize_t n = ::recv(fd, chunk, sizeof(chunk), 0);
        if (n <= 0) break;
        text.append(chunk, static_cast<size_t>(n));
      }
      ::close(fd);
      std::lock_guard<std::mutex> lock(mutex_);
      programs_.push_back(text);
      if (text.find("stopj") != std::string::npos && text.find("movej") == std::string::npos) targets_.clear();
      for (auto it = std::sregex_iterator(text.begin(), text.end(), movej); it != std::sregex_iterator(); ++it) {
        std::vector<double> q;
        std::stringstream ss((*it)[1].str());
        std::string item;
        while (std::getline(ss, item, ',')) q.push_back(std::stod(item));
        if (q.size() == 6) targets_.push_back(q);
      }
    }
  }

  static constexpr double kSpeed = 1.0;
  int realtime_fd_ = -1, script_fd_ = -1;
  std::atomic<bool> running_{true}, valid_{false};
  std::atomic<int> garbage_connections_{0};
  std::mutex mutex_;
  std::vector<double> q_, qd_ = std::vector<double>(6, 0.0);
  std::deque<std::vector<double>> targets_;
  std::vector<std::string> programs_;
  std::thread realtime_thread_, script_thread_;
};

class MinimalControllerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { controller_ = new MinimalController(); }
  static void TearDownTestSuite() { delete controller_; }
  void SetUp() override {
    ASSERT_TRUE(controller_->listening()) << "ports 31202/31203 busy";
    status_sub_ = nh_.subscribe("robot_status", 10, &MinimalControllerTest::onStatus, this);
    joint_sub_ = nh_.subscribe("joint_states", 10, &MinimalControllerTest::onJoints, this);
    client_ = std::make_unique<Client>(nh_, "execute_path", false);
    ASSERT_TRUE(spinUntil([&] { return client_->isServerConnected() && status_count_ > 0; }, 30.0));
  }
  void onStatus(const leaf_probe::RobotStatus& msg) {
    status_ = msg;
    ++status_count_;
  }
  void onJoints(const sensor_msgs::JointState& msg) { q_ = msg.position; }

  static MinimalController* controller_;
  ros::NodeHandle nh_;
  ros::Subscriber status_sub_, joint_sub_;
  std::unique_ptr<Client> client_;
  leaf_probe::RobotStatus status_;
  int status_count_ = 0;
  std::vector<double> q_;
};
MinimalController* MinimalControllerTest::controller_ = nullptr;

TEST_F(MinimalControllerTest, GarbageNeverCrashesTheDriverAndSendsNoMotion) {
  ASSERT_TRUE(spinUntil([&] { return controller_->garbageConnections() >= 12 && status_.rejected_packets > 20; }, 60.0))
      << controller_->garbageConnections() << " garbage connections, " << status_.rejected_packets << " rejected";
  // The driver is alive (still publishing status) and not ready.
  const int before = status_count_;
  ASSERT_TRUE(spinUntil([&] { return status_count_ > before + 3; }, 5.0)) << "ur_driver stopped publishing";
  EXPECT_FALSE(status_.ready);
  EXPECT_FALSE(status_.not_ready_reason.empty());
  leaf_probe::ExecutePathGoal goal;
  trajectory_msgs::JointTrajectoryPoint p;
  p.positions = controller_->joints();
  goal.trajectory.points = {p, p};
  client_->sendGoal(goal);
  ASSERT_TRUE(spinUntil([&] { return client_->getState().isDone(); }, 10.0));
  EXPECT_EQ(client_->getResult()->code, Result::NOT_READY) << client_->getResult()->message;
  EXPECT_TRUE(controller_->programs().empty()) << "motion was sent to a controller answering garbage";
  EXPECT_NE(client_->getResult()->message.find("not ready"), std::string::npos) << client_->getResult()->message;
  // Nothing listens on the dashboard port (31199): a clear error, not a hang or a crash.
  std_srvs::Trigger power_on;
  ASSERT_TRUE(ros::service::call("power_on", power_on));
  EXPECT_FALSE(power_on.response.success);
  EXPECT_NE(power_on.response.message.find("127.0.0.1:31199"), std::string::npos) << power_on.response.message;
  EXPECT_NE(power_on.response.message.find("refused"), std::string::npos) << power_on.response.message;
  std::cout << "figure: " << controller_->garbageConnections() << " garbage connections, " << status_.rejected_packets
            << " packets rejected, driver alive" << std::endl;
}

TEST_F(MinimalControllerTest, ExecutesAPathOnAnOlderController) {
  controller_->serveValid();
  ASSERT_TRUE(spinUntil([&] { return status_.ready && q_.size() == 6; }, 30.0)) << status_.not_ready_reason;
  EXPECT_NE(status_.packet_layout.find("1044"), std::string::npos) << status_.packet_layout;
  EXPECT_FALSE(status_.program_state_known);
  EXPECT_EQ(status_.robot_mode, "RUNNING");
  const std::vector<double> q0 = q_;
  leaf_probe::ExecutePathGoal goal;
  goal.mode = leaf_probe::ExecutePathGoal::MODE_MOVEJ;
  for (int k = 0; k < 3; ++k) {
    trajectory_msgs::JointTrajectoryPoint p;
    p.positions = q0;
    p.positions[0] += 0.1 * k;
    p.positions[4] -= 0.05 * k;
    goal.trajectory.points.push_back(p);
  }
  client_->sendGoal(goal);
  ASSERT_TRUE(spinUntil([&] { return client_->getState().isDone(); }, 30.0));
  const auto r = client_->getResult();
  EXPECT_EQ(r->code, Result::SUCCESS) << r->message;
  EXPECT_LT(r->final_joint_error_rad, 1e-3);
  const auto q = controller_->joints();
  EXPECT_NEAR(q[0], q0[0] + 0.2, 1e-3);
  EXPECT_NEAR(q[4], q0[4] - 0.1, 1e-3);
  const auto programs = controller_->programs();
  ASSERT_EQ(programs.size(), 1u);
  EXPECT_NE(programs[0].find("def leaf_probe_path():"), std::string::npos);
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "ur_driver_minimal_itest");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
