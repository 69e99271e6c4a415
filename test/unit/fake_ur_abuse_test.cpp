// The fake controller under abuse: finished connections are cleaned up, clients beyond the per-port bound are
// refused, speedj stops at the joint limits with a protective stop, every URScript argument is range-checked.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "leaf_probe/fake_ur/fake_ur_arm.h"
#include "leaf_probe/fake_ur/fake_ur_controller.h"
#include "leaf_probe/fake_ur/fake_ur_script.h"

namespace leaf_probe {
namespace {

int connectTo(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

std::string readLine(int fd) {
  std::string line;
  char c;
  while (true) {
    pollfd pfd{fd, POLLIN, 0};
    if (::poll(&pfd, 1, 5000) <= 0) return line;
    if (::recv(fd, &c, 1, 0) != 1 || c == '\n') return line;
    line += c;
  }
}

/// Waits (bounded) for a condition the controller's own threads make true.
template <typename Pred>
bool eventually(Pred p, double timeout_s = 5.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (p()) return true;
    std::this_thread::yield();
  }
  return p();
}

std::unique_ptr<FakeUrController> startController(size_t max_clients = 4) {
  FakeUrControllerConfig config;
  config.urscript_port = config.realtime_port = config.rtde_port = config.dashboard_port = 0;
  config.max_clients_per_port = max_clients;
  config.log = [](const std::string&) {};
  auto c = FakeUrController::start(config);
  EXPECT_TRUE(c.ok()) << c.error();
  return std::move(*c);
}

TEST(FakeUrAbuse, FinishedConnectionsAreJoined) {
  auto controller = startController();
  // Each connection is served before it is closed (the dashboard's greeting, the real-time port's first bytes), so
  // none is still waiting in the listen queue when the thread count is checked.
  for (int i = 0; i < 120; ++i) {
    // Below the per-port bound (4 here), so no connection is refused: that is the next test.
    ASSERT_TRUE(eventually([&] { return controller->clientCount() < 3; }));
    const bool dashboard = i % 2 == 0;
    const int fd = connectTo(controller->port(dashboard ? FakeUrPort::kDashboard : FakeUrPort::kRealtime));
    ASSERT_GE(fd, 0);
    if (dashboard) {
      ASSERT_NE(readLine(fd).find("Connected"), std::string::npos) << "connection " << i << " not served";
    } else {
      char header[4];
      pollfd pfd{fd, POLLIN, 0};
      ASSERT_EQ(::poll(&pfd, 1, 5000), 1) << "connection " << i << " not served";
      ASSERT_GT(::recv(fd, header, sizeof(header), 0), 0);
    }
    ::close(fd);
  }
  EXPECT_TRUE(eventually([&] { return controller->clientThreadCount() == 0; }))
      << controller->clientThreadCount() << " client threads left after 120 closed connections";
  // Still serving.
  const int fd = connectTo(controller->port(FakeUrPort::kDashboard));
  EXPECT_NE(readLine(fd).find("Connected"), std::string::npos);
  ::close(fd);
}

TEST(FakeUrAbuse, ClientsBeyondTheBoundAreRefused) {
  auto controller = startController(3);
  const int port = controller->port(FakeUrPort::kDashboard);
  std::vector<int> fds;
  for (int i = 0; i < 3; ++i) {
    fds.push_back(connectTo(port));
    EXPECT_NE(readLine(fds.back()).find("Connected"), std::string::npos);
  }
  const int extra = connectTo(port);
  const std::string refusal = readLine(extra);
  EXPECT_NE(refusal.find("too many clients"), std::string::npos) << refusal;
  ::close(extra);
  ::close(fds.back());
  fds.pop_back();
  // A slot is free again once the closed connection is cleaned up.
  EXPECT_TRUE(eventually([&] {
    const int fd = connectTo(port);
    const bool ok = readLine(fd).find("Connected") != std::string::npos;
    ::close(fd);
    return ok;
  }));
  for (int fd : fds) ::close(fd);
}

TEST(FakeUrAbuse, SpeedjStopsAtTheJointLimit) {
  FakeUrArmConfig config;
  config.initial_q.setZero();
  FakeUrArm arm(config);
  JointVector qd = JointVector::Zero();
  qd[0] = 3.0;
  ASSERT_TRUE(arm.speedJ(qd, 20.0, 6.0).ok());
  double max_q = 0.0;
  for (int i = 0; i < 8 * 125; ++i) {
    arm.step(1.0 / 125.0);
    max_q = std::max(max_q, arm.state().q_actual[0]);
  }
  EXPECT_LE(max_q, config.upper_limit_rad[0] + 1e-12);
  EXPECT_GT(max_q, config.upper_limit_rad[0] - 1.0);  // it did drive towards the limit
  EXPECT_EQ(arm.state().safety_mode, UrSafetyMode::kProtectiveStop);
  EXPECT_FALSE(arm.state().moving);
  // Servoj beyond the limit is refused.
  ASSERT_TRUE(arm.unlockProtectiveStop().ok());
  JointVector far = arm.state().q_actual;
  far[0] = 7.0;
  EXPECT_FALSE(arm.servoJ(far, 0.008).ok());
}

TEST(FakeUrAbuse, EveryNumericArgumentIsRangeChecked) {
  const std::string q = "[0, -1.5, 1.5, -1.5, -1.5, 0]";
  for (const std::string& bad : std::vector<std::string>{"set_tcp(p[0, 0, 5, 0, 0, 0])",
                                                         "set_tcp(p[0, 0, 0.1, 0, 0, 9])",
                                                         "movej(" + q + ", a=-1)",
                                                         "movej(" + q + ", a=1e9)",
                                                         "movej(" + q + ", v=0)",
                                                         "movej(" + q + ", t=-2)",
                                                         "movej(" + q + ", r=10)",
                                                         "movej(" + q + ", z=1)",
                                                         "movej(" + q + ", 1, 1, 0, 0, 9)",
                                                         "movej(" + q + ", a=1, a=2)",
                                                         "movej([0, 0, 0, 0, 0, 100])",
                                                         "servoj(" + q + ", t=0.008, gain=5)",
                                                         "servoj(" + q + ", t=0.008, lookahead_time=3)",
                                                         "speedj([30, 0, 0, 0, 0, 0], 1, 1)",
                                                         "stopj(0)",
                                                         "sleep(-1)",
                                                         "set_payload(500)",
                                                         "set_digital_out(9, True)",
                                                         "set_digital_out(1.5, True)",
                                                         "movel(p[9, 0, 0, 0, 0, 0])"}) {
    EXPECT_FALSE(parseUrScript(bad).ok()) << bad;
  }
  for (const std::string& good :
       std::vector<std::string>{"set_tcp(p[0, 0, 0.2, 0, 0, 3.1])", "movej(" + q + ", a=1.4, v=1.05, r=0.02)",
                                "servoj(" + q + ", t=0.008, lookahead_time=0.1, gain=300)", "stopj(2)",
                                "speedj([0.5, 0, 0, 0, 0, 0], a=2, t=1)", "set_digital_out(3, False)",
                                "movel(p[0.5, 0.2, 0.3, 0, 3.14, 0], a=1.2, v=0.25)"}) {
    auto parsed = parseUrScript(good);
    EXPECT_TRUE(parsed.ok()) << good << ": " << parsed.error();
  }
}

}  // namespace
}  // namespace leaf_probe
