// Talks to the fake controller over TCP with plain POSIX sockets (no driver), on ephemeral ports.
#include "leaf_probe/fake_ur/fake_ur_controller.h"
#include "leaf_probe/common/package_paths.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/fake_ur/fake_ur_protocol.h"

namespace leaf_probe {
namespace {

constexpr int kTimeoutMs = 5000;  // upper bound for any wait on the socket; tests finish far sooner

class Client {
 public:
  explicit Client(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
  }
  ~Client() { ::close(fd_); }
  bool connected() const { return connected_; }
  bool send(const std::string& s) { return ::send(fd_, s.data(), s.size(), MSG_NOSIGNAL) == ssize_t(s.size()); }
  bool send(const std::vector<uint8_t>& b) {
    return ::send(fd_, b.data(), b.size(), MSG_NOSIGNAL) == ssize_t(b.size());
  }
  /// Reads exactly n bytes; false on timeout or close.
  bool read(size_t n, std::vector<uint8_t>& out) {
    out.resize(n);
    size_t got = 0;
    while (got < n) {
      pollfd pfd{fd_, POLLIN, 0};
      if (::poll(&pfd, 1, kTimeoutMs) <= 0) return false;
      const ssize_t r = ::recv(fd_, out.data() + got, n - got, 0);
      if (r <= 0) return false;
      got += static_cast<size_t>(r);
    }
    return true;
  }
  bool readLine(std::string& line) {
    line.clear();
    std::vector<uint8_t> c;
    while (read(1, c)) {
      if (c[0] == '\n') return true;
      line += static_cast<char>(c[0]);
    }
    return false;
  }
  /// One real-time packet: length header, then the body.
  bool readRealtime(std::vector<uint8_t>& packet) {
    std::vector<uint8_t> header;
    if (!read(4, header)) return false;
    const uint32_t size = (uint32_t(header[0]) << 24) | (header[1] << 16) | (header[2] << 8) | header[3];
    if (size < 4 || size > 10000) return false;
    std::vector<uint8_t> body;
    if (!read(size - 4, body)) return false;
    packet = header;
    packet.insert(packet.end(), body.begin(), body.end());
    return true;
  }
  bool readRtde(uint8_t& type, std::vector<uint8_t>& payload) {
    std::vector<uint8_t> header;
    if (!read(3, header)) return false;
    type = header[2];
    const size_t size = (header[0] << 8) | header[1];
    return read(size - 3, payload);
  }
  /// Whether the peer closed the connection (reads until EOF or timeout).
  bool closedByPeer() {
    char buffer[4096];
    for (;;) {
      pollfd pfd{fd_, POLLIN, 0};
      if (::poll(&pfd, 1, kTimeoutMs) <= 0) return false;
      const ssize_t r = ::recv(fd_, buffer, sizeof(buffer), 0);
      if (r <= 0) return true;
    }
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
};

JointVector qActual(const std::vector<uint8_t>& packet) {
  JointVector q;
  for (int i = 0; i < 6; ++i) q[i] = readBigEndianDouble(packet.data() + ur_realtime::kQActualOffset + 8 * i);
  return q;
}

class FakeUrControllerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    FakeUrControllerConfig config;
    config.urscript_port = config.realtime_port = config.rtde_port = config.dashboard_port = 0;  // ephemeral
    config.log = [](const std::string&) {};
    auto started = FakeUrController::start(config);
    ASSERT_TRUE(started.ok()) << started.error();
    controller_ = std::move(started.value());
  }
  int port(FakeUrPort p) const { return controller_->port(p); }

  std::unique_ptr<FakeUrController> controller_;
};

TEST_F(FakeUrControllerTest, MoveJOverTcpConvergesOnTheRealtimePort) {
  Client script(port(FakeUrPort::kUrScript));
  Client realtime(port(FakeUrPort::kRealtime));
  ASSERT_TRUE(script.connected());
  ASSERT_TRUE(realtime.connected());
  std::vector<uint8_t> packet;
  ASSERT_TRUE(realtime.readRealtime(packet));
  ASSERT_EQ(packet.size(), ur_realtime::kPacketSize);
  const JointVector start = qActual(packet);
  JointVector goal = start;
  goal[0] += 0.3;
  goal[2] -= 0.2;
  char line[256];
  std::snprintf(line, sizeof(line), "movej([%.6f, %.6f, %.6f, %.6f, %.6f, %.6f], a=8.0, v=3.0)\n", goal[0], goal[1],
                goal[2], goal[3], goal[4], goal[5]);
  ASSERT_TRUE(script.send(line));
  double first_time = readBigEndianDouble(packet.data() + ur_realtime::kTimeOffset), last_time = first_time;
  bool moved = false, converged = false;
  for (int i = 0; i < 1000 && !converged; ++i) {  // <= 8 s of packets at 125 Hz
    ASSERT_TRUE(realtime.readRealtime(packet));
    const JointVector q = qActual(packet);
    moved = moved || (q - start).norm() > 1e-3;
    converged = (q - goal).cwiseAbs().maxCoeff() < 1e-6;
    const double t = readBigEndianDouble(packet.data() + ur_realtime::kTimeOffset);
    EXPECT_GE(t, last_time);
    last_time = t;
  }
  EXPECT_TRUE(moved);
  EXPECT_TRUE(converged);
  // Packet times advance by the control period (125 Hz).
  ASSERT_TRUE(realtime.readRealtime(packet));
  const double t1 = readBigEndianDouble(packet.data() + ur_realtime::kTimeOffset);
  ASSERT_TRUE(realtime.readRealtime(packet));
  EXPECT_NEAR(readBigEndianDouble(packet.data() + ur_realtime::kTimeOffset) - t1, 0.008, 1e-9);
}

TEST(FakeUrControllerEncoders, ReportTrueJointsPlusOffsetAndNoiseAndServoTheReportedOnes) {
  FakeUrControllerConfig config;
  config.urscript_port = config.realtime_port = config.rtde_port = config.dashboard_port = 0;
  config.log = [](const std::string&) {};
  config.time_scale = 10.0;
  config.encoder_offset_rad << 4e-4, -3e-4, 2e-4, -5e-4, 6e-4, -1e-4;
  config.encoder_noise_rad = 5e-5;
  auto started = FakeUrController::start(config);
  ASSERT_TRUE(started.ok()) << started.error();
  FakeUrController& controller = **started;
  Client script(controller.port(FakeUrPort::kUrScript));
  Client realtime(controller.port(FakeUrPort::kRealtime));
  ASSERT_TRUE(script.connected() && realtime.connected());
  std::vector<uint8_t> packet;
  ASSERT_TRUE(realtime.readRealtime(packet));
  // A command in the reported frame: the arm really goes to goal - offset, the encoders read goal (+ noise).
  const JointVector goal = qActual(packet) + JointVector::Constant(0.05);
  char line[256];
  std::snprintf(line, sizeof(line), "movej([%.6f, %.6f, %.6f, %.6f, %.6f, %.6f], a=8.0, v=3.0)\n", goal[0], goal[1],
                goal[2], goal[3], goal[4], goal[5]);
  ASSERT_TRUE(script.send(line));
  bool arrived = false;
  for (int i = 0; i < 2000 && !arrived; ++i) {
    ASSERT_TRUE(realtime.readRealtime(packet));
    arrived = !controller.state().moving &&
              (controller.state().q_actual - (goal - config.encoder_offset_rad)).cwiseAbs().maxCoeff() < 1e-6;
  }
  ASSERT_TRUE(arrived);
  // At rest: the reported joints scatter about goal with the noise; their mean is goal.
  Eigen::Matrix<double, 6, 1> sum = Eigen::Matrix<double, 6, 1>::Zero(), sum_sq = sum;
  constexpr int kPackets = 200;
  for (int i = 0; i < kPackets; ++i) {
    ASSERT_TRUE(realtime.readRealtime(packet));
    const JointVector d = qActual(packet) - goal;
    sum += d;
    sum_sq += d.cwiseProduct(d);
  }
  const Eigen::Matrix<double, 6, 1> mean = sum / kPackets;
  const Eigen::Matrix<double, 6, 1> sigma = (sum_sq / kPackets - mean.cwiseProduct(mean)).cwiseSqrt();
  EXPECT_LT(mean.cwiseAbs().maxCoeff(), 5.0 * config.encoder_noise_rad / std::sqrt(kPackets));
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(sigma[i], config.encoder_noise_rad, 0.3 * config.encoder_noise_rad) << i;
  // The truth is apart from what is reported by the offset (up to the noise).
  const JointVector reported = controller.reportedState().q_actual, truth = controller.state().q_actual;
  EXPECT_LT((reported - truth - config.encoder_offset_rad).cwiseAbs().maxCoeff(), 6.0 * config.encoder_noise_rad);
  EXPECT_LT((controller.reportedState().q_target - goal).cwiseAbs().maxCoeff(), 1e-6);  // goal as printed: 6 digits
}

TEST_F(FakeUrControllerTest, MalformedScriptIsLoggedAndServerKeepsServing) {
  Client script(port(FakeUrPort::kUrScript));
  ASSERT_TRUE(script.connected());
  ASSERT_TRUE(script.send("movej([1, 2, 3], a=1.4)\nthis is not urscript\n"));
  const JointVector goal = controller_->state().q_actual + JointVector::Constant(0.05);
  char line[256];
  std::snprintf(line, sizeof(line), "movej([%.6f, %.6f, %.6f, %.6f, %.6f, %.6f], a=8.0, v=3.0)\n", goal[0], goal[1],
                goal[2], goal[3], goal[4], goal[5]);
  ASSERT_TRUE(script.send(line));
  Client realtime(port(FakeUrPort::kRealtime));
  std::vector<uint8_t> packet;
  bool converged = false;
  for (int i = 0; i < 1000 && !converged; ++i) {
    ASSERT_TRUE(realtime.readRealtime(packet));
    converged = (qActual(packet) - goal).cwiseAbs().maxCoeff() < 1e-6;
  }
  EXPECT_TRUE(converged);
  int errors = 0;
  for (const auto& l : controller_->recentLog()) errors += l.find("URScript rejected") != std::string::npos;
  EXPECT_EQ(errors, 2);
}

TEST_F(FakeUrControllerTest, RtdeHandshakeRecipeAndData) {
  Client rtde_client(port(FakeUrPort::kRtde));
  ASSERT_TRUE(rtde_client.connected());
  uint8_t type = 0;
  std::vector<uint8_t> payload;
  std::vector<uint8_t> body;
  putU16(body, 2);
  ASSERT_TRUE(rtde_client.send(rtdePackage(rtde::kRequestProtocolVersion, body)));
  ASSERT_TRUE(rtde_client.readRtde(type, payload));
  EXPECT_EQ(type, rtde::kRequestProtocolVersion);
  ASSERT_EQ(payload.size(), 1u);
  EXPECT_EQ(payload[0], 1);

  ASSERT_TRUE(rtde_client.send(rtdePackage(rtde::kGetUrControlVersion, {})));
  ASSERT_TRUE(rtde_client.readRtde(type, payload));
  EXPECT_EQ(type, rtde::kGetUrControlVersion);
  ASSERT_EQ(payload.size(), 16u);
  EXPECT_EQ(payload[3], 3);  // major

  // Unknown names are answered NOT_FOUND.
  body.clear();
  putDouble(body, 125.0);
  const std::string bad = "timestamp,actual_banana";
  body.insert(body.end(), bad.begin(), bad.end());
  ASSERT_TRUE(rtde_client.send(rtdePackage(rtde::kControlPackageSetupOutputs, body)));
  ASSERT_TRUE(rtde_client.readRtde(type, payload));
  EXPECT_EQ(type, rtde::kControlPackageSetupOutputs);
  EXPECT_EQ(payload[0], 0);
  EXPECT_EQ(std::string(payload.begin() + 1, payload.end()), "DOUBLE,NOT_FOUND");

  body.clear();
  putDouble(body, 25.0);
  const std::string names = "timestamp,actual_q,actual_qd,actual_TCP_pose,robot_mode,safety_mode";
  body.insert(body.end(), names.begin(), names.end());
  ASSERT_TRUE(rtde_client.send(rtdePackage(rtde::kControlPackageSetupOutputs, body)));
  ASSERT_TRUE(rtde_client.readRtde(type, payload));
  const uint8_t recipe = payload[0];
  EXPECT_GE(recipe, 1);
  EXPECT_EQ(std::string(payload.begin() + 1, payload.end()), "DOUBLE,VECTOR6D,VECTOR6D,VECTOR6D,INT32,INT32");

  ASSERT_TRUE(rtde_client.send(rtdePackage(rtde::kControlPackageStart, {})));
  ASSERT_TRUE(rtde_client.readRtde(type, payload));
  EXPECT_EQ(type, rtde::kControlPackageStart);
  EXPECT_EQ(payload[0], 1);

  const JointVector q = controller_->state().q_actual;
  double previous_t = -1.0;
  for (int k = 0; k < 4; ++k) {
    ASSERT_TRUE(rtde_client.readRtde(type, payload));
    ASSERT_EQ(type, rtde::kDataPackage);
    ASSERT_EQ(payload.size(), 1u + 8 + 3 * 48 + 4 + 4);
    EXPECT_EQ(payload[0], recipe);
    const double t = readBigEndianDouble(payload.data() + 1);
    if (previous_t >= 0.0) {
      EXPECT_NEAR(t - previous_t, 1.0 / 25.0, 1e-9);  // requested frequency
    }
    previous_t = t;
    for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(readBigEndianDouble(payload.data() + 9 + 8 * i), q[i]);
    EXPECT_EQ(payload[payload.size() - 5], 7);  // robot_mode RUNNING (last byte of the int32)
    EXPECT_EQ(payload[payload.size() - 1], 1);  // safety_mode NORMAL
  }
  ASSERT_TRUE(rtde_client.send(rtdePackage(rtde::kControlPackagePause, {})));
  for (;;) {  // data packages already in flight may precede the pause reply
    ASSERT_TRUE(rtde_client.readRtde(type, payload));
    if (type != rtde::kDataPackage) break;
  }
  EXPECT_EQ(type, rtde::kControlPackagePause);
}

TEST_F(FakeUrControllerTest, MalformedRtdePackageClosesOnlyThatClient) {
  Client bad(port(FakeUrPort::kRtde));
  Client good(port(FakeUrPort::kRtde));
  ASSERT_TRUE(bad.send(std::vector<uint8_t>{0, 1, 'V'}));  // size 1 < header
  EXPECT_TRUE(bad.closedByPeer());
  std::vector<uint8_t> body;
  putU16(body, 2);
  ASSERT_TRUE(good.send(rtdePackage(rtde::kRequestProtocolVersion, body)));
  uint8_t type = 0;
  std::vector<uint8_t> payload;
  ASSERT_TRUE(good.readRtde(type, payload));
  EXPECT_EQ(payload[0], 1);
}

TEST_F(FakeUrControllerTest, DashboardAndProtectiveStop) {
  Client dash(port(FakeUrPort::kDashboard));
  std::string line;
  ASSERT_TRUE(dash.readLine(line));
  EXPECT_EQ(line, "Connected: Universal Robots Dashboard Server");
  auto ask = [&](const std::string& cmd) {
    std::string reply;
    EXPECT_TRUE(dash.send(cmd + "\n"));
    EXPECT_TRUE(dash.readLine(reply));
    return reply;
  };
  EXPECT_EQ(ask("robotmode"), "Robotmode: RUNNING");
  EXPECT_EQ(ask("safetymode"), "Safetymode: NORMAL");
  controller_->injectProtectiveStop();
  EXPECT_EQ(ask("safetymode"), "Safetymode: PROTECTIVE_STOP");
  EXPECT_FALSE(controller_->submitScript("movej([0,0,0,0,0,0])").ok());
  EXPECT_EQ(ask("close popup"), "closing popup");
  EXPECT_EQ(ask("unlock protective stop"), "Protective stop releasing");
  EXPECT_EQ(ask("safetymode"), "Safetymode: NORMAL");
  EXPECT_EQ(ask("play"), "Failed to execute: play");  // nothing accepted yet
  ASSERT_TRUE(controller_->submitScript("sleep(0.01)").ok());
  EXPECT_EQ(ask("stop"), "Stopped");
  EXPECT_EQ(ask("play"), "Starting program");  // replays the last accepted program
  EXPECT_EQ(ask("power off"), "Powering off");
  EXPECT_EQ(ask("robotmode"), "Robotmode: POWER_OFF");
  EXPECT_EQ(ask("power on"), "Powering on");
  EXPECT_EQ(ask("brake release"), "Brake releasing");
  EXPECT_EQ(ask("robotmode"), "Robotmode: RUNNING");
  EXPECT_EQ(ask("fly away"), "could not understand: 'fly away'");
  EXPECT_EQ(ask("quit"), "Disconnected");
  EXPECT_TRUE(dash.closedByPeer());
}

TEST_F(FakeUrControllerTest, ProtectiveStopShowsOnTheRealtimePortAndAbortsTheProgram) {
  Client realtime(port(FakeUrPort::kRealtime));
  const JointVector start = controller_->state().q_actual;
  JointVector goal = start;
  goal[0] -= 1.6;
  char line[256];
  std::snprintf(line, sizeof(line), "movej([%.6f, %.6f, %.6f, %.6f, %.6f, %.6f], a=2, v=1)", goal[0], goal[1], goal[2],
                goal[3], goal[4], goal[5]);
  ASSERT_TRUE(controller_->submitScript(line).ok());
  std::vector<uint8_t> packet;
  bool moving = false;
  for (int i = 0; i < 500 && !moving; ++i) {  // wait until the arm is under way
    ASSERT_TRUE(realtime.readRealtime(packet));
    moving = std::abs(readBigEndianDouble(packet.data() + ur_realtime::kQdActualOffset)) > 0.2;
  }
  ASSERT_TRUE(moving);
  controller_->injectProtectiveStop();
  EXPECT_FALSE(controller_->programRunning());
  bool stopped = false;
  for (int i = 0; i < 500 && !stopped; ++i) {
    ASSERT_TRUE(realtime.readRealtime(packet));
    const double safety = readBigEndianDouble(packet.data() + ur_realtime::kSafetyModeOffset);
    double speed = 0.0;
    for (int j = 0; j < 6; ++j)
      speed += std::abs(readBigEndianDouble(packet.data() + ur_realtime::kQdActualOffset + 8 * j));
    stopped = safety == 3.0 && speed == 0.0;
  }
  EXPECT_TRUE(stopped);
  const double q0 = controller_->state().q_actual[0];
  EXPECT_LT(q0, start[0] - 1e-3);  // moved
  EXPECT_GT(q0, goal[0] + 0.3);    // but stopped short of the goal
}

TEST_F(FakeUrControllerTest, DropConnectionsClosesClientsButKeepsListening) {
  Client a(port(FakeUrPort::kRealtime));
  Client b(port(FakeUrPort::kDashboard));
  std::vector<uint8_t> packet;
  ASSERT_TRUE(a.readRealtime(packet));
  controller_->dropConnections();
  EXPECT_TRUE(a.closedByPeer());
  EXPECT_TRUE(b.closedByPeer());
  Client c(port(FakeUrPort::kRealtime));
  ASSERT_TRUE(c.connected());
  EXPECT_TRUE(c.readRealtime(packet));
}

TEST(FakeUrControllerKinematicsTest, TcpPoseIsForwardKinematicsAndMoveLAcceptsPoses) {
  FakeUrControllerConfig config;
  config.urscript_port = config.realtime_port = config.rtde_port = config.dashboard_port = 0;
  config.log = [](const std::string&) {};
  useUrKinematics(config);
  auto controller = FakeUrController::start(config);
  ASSERT_TRUE(controller.ok());
  const UrKinematics kinematics;
  Client realtime((*controller)->port(FakeUrPort::kRealtime));
  std::vector<uint8_t> packet;
  ASSERT_TRUE(realtime.readRealtime(packet));
  ASSERT_TRUE(realtime.readRealtime(packet));  // the first may predate the first control tick
  const Isometry T = kinematics.forward(qActual(packet));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(readBigEndianDouble(packet.data() + ur_realtime::kToolVectorActualOffset + 8 * i), T.translation()[i],
                1e-9);
  }
  // movel to a pose 5 cm lower: the flange arrives there.
  Isometry goal = T;
  goal.translation().z() -= 0.05;
  const Eigen::AngleAxisd aa(goal.linear());
  const Eigen::Vector3d r = aa.axis() * aa.angle();
  char line[256];
  std::snprintf(line, sizeof(line), "movel(p[%.9f, %.9f, %.9f, %.9f, %.9f, %.9f], a=1.2, v=0.5)\n",
                goal.translation().x(), goal.translation().y(), goal.translation().z(), r.x(), r.y(), r.z());
  ASSERT_TRUE((*controller)->submitScript(line).ok());
  bool arrived = false;
  for (int i = 0; i < 1000 && !arrived; ++i) {
    ASSERT_TRUE(realtime.readRealtime(packet));
    const Isometry now = kinematics.forward(qActual(packet));
    arrived = (now.translation() - goal.translation()).norm() < 1e-6 && !(*controller)->programRunning();
  }
  EXPECT_TRUE(arrived);
  // set_tcp: the reported TCP pose moves to the tool tip.
  ASSERT_TRUE((*controller)->submitScript("set_tcp(p[0, 0, 0.2485, 0, 0, 0])").ok());
  bool offset = false;
  for (int i = 0; i < 100 && !offset; ++i) {
    ASSERT_TRUE(realtime.readRealtime(packet));
    Eigen::Vector3d tcp;
    for (int k = 0; k < 3; ++k)
      tcp[k] = readBigEndianDouble(packet.data() + ur_realtime::kToolVectorActualOffset + 8 * k);
    const Isometry flange = kinematics.forward(qActual(packet));
    offset = (tcp - flange * Eigen::Vector3d(0, 0, 0.2485)).norm() < 1e-9;
  }
  EXPECT_TRUE(offset);
}

TEST(FakeUrControllerStartTest, PortInUseIsAClearError) {
  FakeUrControllerConfig config;
  config.urscript_port = config.realtime_port = config.rtde_port = config.dashboard_port = 0;
  config.log = [](const std::string&) {};
  auto first = FakeUrController::start(config);
  ASSERT_TRUE(first.ok());
  FakeUrControllerConfig clash = config;
  clash.rtde_port = (*first)->port(FakeUrPort::kRtde);
  auto second = FakeUrController::start(clash);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.error().find(std::to_string(clash.rtde_port)), std::string::npos) << second.error();
}

TEST(FakeUrControllerStartTest, ShippedConfigLoads) {
  const std::string file = packageDir() + "/config/fake_ur_controller.yaml";
  auto root = loadYamlFile(file);
  ASSERT_TRUE(root.ok()) << root.error();
  auto config = loadFakeUrControllerConfig((*root)["fake_ur_controller"], file);
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->realtime_port, 30003);
  EXPECT_EQ(config->dashboard_port, 29999);
  EXPECT_DOUBLE_EQ(config->control_rate_hz, 125.0);
  EXPECT_DOUBLE_EQ(config->arm.max_speed_rad_s[0], 2.094);
  auto bad = loadFakeUrControllerConfig(YAML::Load("{rtde_port: 70000, turbo: true}"), "f.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("rtde_port"), std::string::npos) << bad.error();
  EXPECT_NE(bad.error().find("turbo"), std::string::npos) << bad.error();
  auto based = loadFakeUrControllerConfig(YAML::Load("{port_base: 40002}"), "f.yaml");
  ASSERT_TRUE(based.ok());
  EXPECT_EQ(based->rtde_port, 40004);
}

TEST(FakeUrControllerStartTest, PortBase) {
  FakeUrControllerConfig config;
  setPortBase(config, 30002);
  EXPECT_EQ(config.urscript_port, 30002);
  EXPECT_EQ(config.realtime_port, 30003);
  EXPECT_EQ(config.rtde_port, 30004);
  EXPECT_EQ(config.dashboard_port, 29999);
}

}  // namespace
}  // namespace leaf_probe
