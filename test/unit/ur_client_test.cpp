// UrClient against the fake controller (in-process, ephemeral ports) and against a garbage-serving socket.
#include "leaf_probe/driver/ur_client.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <random>
#include <thread>

#include "leaf_probe/driver/ur_script.h"
#include "leaf_probe/fake_ur/fake_ur_controller.h"

namespace leaf_probe {
namespace {

constexpr double kWaitS = 5.0;

std::unique_ptr<FakeUrController> startController() {
  FakeUrControllerConfig config;
  config.urscript_port = config.realtime_port = config.rtde_port = config.dashboard_port = 0;
  config.log = [](const std::string&) {};
  auto c = FakeUrController::start(config);
  EXPECT_TRUE(c.ok()) << c.error();
  return std::move(*c);
}

UrClientConfig clientFor(const FakeUrController& c, UrStateInterface interface) {
  UrClientConfig config;
  config.urscript_port = c.port(FakeUrPort::kUrScript);
  config.realtime_port = c.port(FakeUrPort::kRealtime);
  config.rtde_port = c.port(FakeUrPort::kRtde);
  config.dashboard_port = c.port(FakeUrPort::kDashboard);
  config.state_interface = interface;
  config.log = [](const std::string&, const std::string&) {};
  return config;
}

/// Waits for states until `done(status)` holds.
template <typename Pred>
bool waitUntil(const UrClient& client, Pred done, double timeout_s = kWaitS) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    const UrClientStatus s = client.status();
    if (done(s)) return true;
    client.waitForState(s.sequence, 0.05);
  }
  return done(client.status());
}

class UrClientBoth : public ::testing::TestWithParam<UrStateInterface> {};

TEST_P(UrClientBoth, ReadsStateMovesAndReconnects) {
  auto controller = startController();
  UrClient client(clientFor(*controller, GetParam()));
  client.start();
  ASSERT_TRUE(waitUntil(client, [](const UrClientStatus& s) { return s.connected && s.state; }))
      << client.status().reason;
  const UrClientStatus s = client.status();
  EXPECT_TRUE(s.state->q_actual.isApprox(controller->state().q_actual, 1e-9));
  EXPECT_EQ(s.state->robot_mode, ur::RobotMode::kRunning);
  EXPECT_EQ(s.state->safety_mode, ur::SafetyMode::kNormal);
  ASSERT_TRUE(s.state->program_running.has_value());

  JointVector target = s.state->q_actual;
  target[0] += 0.2;
  target[5] -= 0.1;
  ASSERT_TRUE(client.sendScript(ur::movejProgram({s.state->q_actual, target}, ur::MotionParameters{}, 1.0)).ok());
  EXPECT_TRUE(waitUntil(client, [&](const UrClientStatus& st) {
    return st.state && (st.state->q_actual - target).cwiseAbs().maxCoeff() < 1e-6 &&
           st.state->qd_actual.cwiseAbs().maxCoeff() == 0.0;
  }));

  auto reply = client.dashboard("robotmode");
  ASSERT_TRUE(reply.ok()) << reply.error();
  EXPECT_EQ(*reply, "Robotmode: RUNNING");

  const uint64_t connections = client.status().connections;
  controller->dropConnections();
  EXPECT_TRUE(waitUntil(client, [&](const UrClientStatus& st) { return st.connected && st.connections > connections; }))
      << client.status().reason;
  reply = client.dashboard("safetymode");  // the dashboard connection was dropped too: re-opened
  ASSERT_TRUE(reply.ok()) << reply.error();
  EXPECT_EQ(*reply, "Safetymode: NORMAL");
  client.stop();
}

INSTANTIATE_TEST_SUITE_P(Interfaces, UrClientBoth,
                         ::testing::Values(UrStateInterface::kRealtime, UrStateInterface::kRtde));

TEST(UrClient, ReconnectsAfterTheControllerRestarts) {
  auto controller = startController();
  UrClientConfig config = clientFor(*controller, UrStateInterface::kRealtime);
  UrClient client(config);
  client.start();
  ASSERT_TRUE(waitUntil(client, [](const UrClientStatus& s) { return s.connected && s.state; }));
  controller.reset();  // the controller goes away ...
  ASSERT_TRUE(waitUntil(client, [](const UrClientStatus& s) { return !s.connected; }));
  FakeUrControllerConfig again;  // ... and comes back on the same ports, its clock restarted
  again.urscript_port = config.urscript_port;
  again.realtime_port = config.realtime_port;
  again.rtde_port = config.rtde_port;
  again.dashboard_port = config.dashboard_port;
  again.log = [](const std::string&) {};
  auto restarted = FakeUrController::start(again);
  ASSERT_TRUE(restarted.ok()) << restarted.error();
  const uint64_t sequence = client.status().sequence;
  EXPECT_TRUE(waitUntil(client, [&](const UrClientStatus& s) {
    return s.connected && s.connections >= 2 && s.sequence > sequence;
  })) << client.status().reason;
  client.stop();
}

TEST(UrClient, WrongAddressOrPortIsAClearError) {
  UrClientConfig config;
  config.robot_ip = "not-an-ip";
  config.log = [](const std::string&, const std::string&) {};
  UrClient bad_ip(config);
  EXPECT_NE(bad_ip.sendScript("stopj(2)\n").error().find("not an IPv4 address"), std::string::npos);
  // A port nobody listens on: take an ephemeral port and close it.
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  socklen_t len = sizeof(addr);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  config.robot_ip = "127.0.0.1";
  config.realtime_port = config.urscript_port = config.dashboard_port = ntohs(addr.sin_port);
  UrClient closed(config);
  closed.start();
  EXPECT_TRUE(waitUntil(closed, [](const UrClientStatus& s) { return s.reason.find("refused") != std::string::npos; }))
      << closed.status().reason;
  EXPECT_FALSE(closed.status().connected);
  EXPECT_FALSE(closed.dashboard("robotmode").ok());
  closed.stop();
}

/// Serves random bytes, valid-looking length headers with random bodies, and cut packets to every client.
class GarbageServer {
 public:
  GarbageServer() {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
    ::listen(fd_, 4);
    socklen_t len = sizeof(addr);
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    thread_ = std::thread([this] { serve(); });
  }
  ~GarbageServer() {
    running_ = false;
    thread_.join();
    ::close(fd_);
  }
  int port() const { return port_; }
  int served() const { return served_; }

 private:
  void serve() {
    std::mt19937 rng(42);
    while (running_) {
      pollfd pfd{fd_, POLLIN, 0};
      if (::poll(&pfd, 1, 20) <= 0) continue;
      const int c = ::accept(fd_, nullptr, nullptr);
      std::vector<uint8_t> bytes;
      const int kind = served_ % 3;
      if (kind == 0) {
        bytes.resize(rng() % 5000 + 1);
        for (auto& b : bytes) b = static_cast<uint8_t>(rng());
      } else {
        const uint32_t n = kind == 1 ? 1108 : 1044;
        bytes.resize(n);
        for (auto& b : bytes) b = static_cast<uint8_t>(rng());
        bytes[0] = 0;
        bytes[1] = 0;
        bytes[2] = static_cast<uint8_t>(n >> 8);
        bytes[3] = static_cast<uint8_t>(n & 0xff);
        if (kind == 2) bytes.resize(rng() % n);  // cut
      }
      ::send(c, bytes.data(), bytes.size(), MSG_NOSIGNAL);
      ::close(c);
      ++served_;
    }
  }
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> running_{true};
  std::atomic<int> served_{0};
  std::thread thread_;
};

TEST(UrClient, GarbageNeverCrashesAndIsCounted) {
  GarbageServer server;
  UrClientConfig config;
  config.realtime_port = server.port();
  config.reconnect_min_s = config.reconnect_max_s = 0.001;
  config.log = [](const std::string&, const std::string&) {};
  UrClient client(config);
  client.start();
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (server.served() < 60 && std::chrono::steady_clock::now() < end) std::this_thread::yield();
  client.stop();
  EXPECT_GE(server.served(), 60);
  const UrClientStatus s = client.status();
  EXPECT_GT(s.rejected_packets, 10u);
  if (s.state) {
    EXPECT_TRUE(s.state->q_actual.allFinite());
  }
}

}  // namespace
}  // namespace leaf_probe
