// Scenario benchmark: state-to-joint_states latency of ur_driver. This node hosts the fake controller
// (in-process, ports ~port_base..), moves the arm back and forth so every control tick has a unique joint 1
// position, and records the wall time of every tick. For each joint_states message of ur_driver, latency = receipt
// time - the time of the tick with that position. Baseline in the same run: a plain TCP client in this process
// reading the same real-time stream (socket transport alone, no decoding, no ROS). Writes JSON (~output).
// Run: roslaunch leaf_probe bench_ur_driver_latency.launch (test/bench/ros/), or see docs/driver.md.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <ros/ros.h>
#include <sensor_msgs/JointState.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>
#include <unordered_map>
#include <unordered_set>

#include "leaf_probe/common/json.h"
#include "leaf_probe/fake_ur/fake_ur_controller.h"

namespace {

using Clock = std::chrono::steady_clock;

struct Stats {
  double median_ms = 0, p99_ms = 0, p1_ms = 0, max_ms = 0;
  size_t n = 0;
};

Stats stats(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1)))] * 1000.0; };
  s.median_ms = at(0.5);
  s.p99_ms = at(0.99);
  s.p1_ms = at(0.01);
  s.max_ms = v.back() * 1000.0;
  return s;
}

leaf_probe::Json statsJson(const Stats& s) {
  return {{"n", s.n}, {"median_ms", s.median_ms}, {"p1_ms", s.p1_ms}, {"p99_ms", s.p99_ms}, {"max_ms", s.max_ms}};
}

class TickClock {
 public:
  void record(double q0) {
    const auto now = Clock::now();
    std::lock_guard<std::mutex> lock(mutex_);
    auto [it, inserted] = times_.emplace(q0, now);
    if (!inserted) ambiguous_.insert(q0);
  }
  /// The tick time of a unique position; a match older than 1 s is a position the arm came back to (the newer
  /// tick may not be recorded yet) and is not used.
  bool lookup(double q0, Clock::time_point& t) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (ambiguous_.count(q0)) return false;
    auto it = times_.find(q0);
    if (it == times_.end() || Clock::now() - it->second > std::chrono::seconds(1)) return false;
    t = it->second;
    return true;
  }

 private:
  std::mutex mutex_;
  std::unordered_map<double, Clock::time_point> times_;
  std::unordered_set<double> ambiguous_;
};

double readDouble(const uint8_t* p) {
  uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits = (bits << 8) | p[i];
  double v;
  std::memcpy(&v, &bits, 8);
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace leaf_probe;
  ros::init(argc, argv, "bench_ur_driver_latency");
  ros::NodeHandle nh, pnh("~");
  int port_base = 31402;
  double duration_s = 20.0;
  std::string output;
  pnh.getParam("port_base", port_base);
  pnh.getParam("duration_s", duration_s);
  pnh.getParam("output", output);

  TickClock ticks;
  FakeUrControllerConfig config;
  setPortBase(config, port_base);
  config.log = [](const std::string&) {};
  config.on_tick = [&ticks](const FakeUrArmState& s) { ticks.record(s.q_actual[0]); };
  auto controller = FakeUrController::start(config);
  if (!controller) {
    std::cerr << controller.error() << std::endl;
    return 1;
  }
  const JointVector home = (*controller)->state().q_actual;
  JointVector away = home;
  away[0] -= 1.0;
  away[2] -= 0.5;
  auto fmt = [](const JointVector& q) {
    std::ostringstream o;
    o << "[" << q[0] << "," << q[1] << "," << q[2] << "," << q[3] << "," << q[4] << "," << q[5] << "]";
    return o.str();
  };
  std::string program = "def bench():\n";
  for (int i = 0; i < 40; ++i) program += "  movej(" + fmt(i % 2 ? home : away) + ", a=1.0, v=0.4)\n";
  program += "end\n";

  std::vector<double> driver_latency, socket_latency;
  std::mutex mutex;
  std::atomic<bool> measuring{false}, done{false};
  auto sub = nh.subscribe<sensor_msgs::JointState>(
      "joint_states", 1000,
      [&](const sensor_msgs::JointStateConstPtr& m) {
        const auto now = Clock::now();
        Clock::time_point t;
        if (!measuring || m->position.empty() || !ticks.lookup(m->position[0], t)) return;
        std::lock_guard<std::mutex> lock(mutex);
        driver_latency.push_back(std::chrono::duration<double>(now - t).count());
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());

  std::thread raw([&] {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>((*controller)->port(FakeUrPort::kRealtime)));
    ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) return;
    std::vector<uint8_t> buffer;
    uint8_t chunk[8192];
    while (!done) {
      pollfd pfd{fd, POLLIN, 0};
      if (::poll(&pfd, 1, 100) <= 0) continue;
      const ssize_t n = ::recv(fd, chunk, sizeof(chunk), 0);
      if (n <= 0) break;
      const auto now = Clock::now();
      buffer.insert(buffer.end(), chunk, chunk + n);
      while (buffer.size() >= 4) {
        const uint32_t len = (uint32_t(buffer[0]) << 24) | (buffer[1] << 16) | (buffer[2] << 8) | buffer[3];
        if (len < 300 || buffer.size() < len) break;
        const double q0 = readDouble(buffer.data() + 252);
        Clock::time_point t;
        if (measuring && ticks.lookup(q0, t)) {
          std::lock_guard<std::mutex> lock(mutex);
          socket_latency.push_back(std::chrono::duration<double>(now - t).count());
        }
        buffer.erase(buffer.begin(), buffer.begin() + len);
      }
    }
    ::close(fd);
  });

  ros::AsyncSpinner spinner(1);
  spinner.start();
  // Wait for ur_driver to publish, then move and measure.
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  while (ros::ok() && sub.getNumPublishers() == 0 && Clock::now() < deadline) ros::WallDuration(0.05).sleep();
  ros::WallDuration(1.0).sleep();
  (*controller)->submitScript(program);
  measuring = true;
  ros::WallDuration(duration_s).sleep();
  measuring = false;
  done = true;
  raw.join();
  spinner.stop();
  std::lock_guard<std::mutex> lock(mutex);
  const Stats d = stats(driver_latency), s = stats(socket_latency);
  const leaf_probe::Json json = {{"benchmark", "ur_driver state-to-joint_states latency"},
                                 {"duration_s", duration_s},
                                 {"driver_joint_states", statsJson(d)},
                                 {"baseline_raw_socket", statsJson(s)},
                                 {"goal", {{"median_ms", 1.0}, {"p99_ms", 4.0}}}};
  const std::string text = leaf_probe::jsonText(json) + "\n";
  std::cout << text;
  if (!output.empty()) std::ofstream(output) << text;
  (*controller)->stop();
  return d.n > 0 ? 0 : 1;
}
