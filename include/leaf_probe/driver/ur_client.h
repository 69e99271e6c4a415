// ROS-free client of a UR controller (CB3 / e-Series) over TCP: a state thread on the real-time interface (30003)
// or RTDE (30004) that reconnects by itself with backoff, a thread-safe snapshot of the latest state (controller
// timestamp + local receive time), URScript programs on 30002 and dashboard commands on 29999.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "leaf_probe/common/result.h"
#include "leaf_probe/driver/ur_protocol.h"

namespace YAML {
class Node;
}

namespace leaf_probe {

enum class UrStateInterface { kRealtime, kRtde };

struct UrClientConfig {
  std::string robot_ip = "127.0.0.1";
  int urscript_port = 30002;
  int realtime_port = 30003;
  int rtde_port = 30004;
  int dashboard_port = 29999;
  UrStateInterface state_interface = UrStateInterface::kRealtime;
  double connect_timeout_s = 1.0;
  double receive_timeout_s = 0.5;  // no state packet for this long: the link is lost, reconnect
  double reconnect_min_s = 0.05;   // backoff between attempts, doubling up to reconnect_max_s
  double reconnect_max_s = 2.0;
  double dashboard_timeout_s = 2.0;
  double rtde_frequency_hz = 125.0;
  /// Receives log lines: level "error", "warn" or "info"; unset: stderr.
  std::function<void(const std::string& level, const std::string& message)> log;
};

/// Parses "realtime" / "rtde".
Result<UrStateInterface> parseStateInterface(const std::string& name);

struct UrClientStatus {
  bool connected = false;  // the state stream is up
  std::string reason;      // why it is not (or the last error of the stream)
  std::optional<ur::RobotState> state;
  std::chrono::steady_clock::time_point received{};  // local time of the last state
  uint64_t sequence = 0;                             // states received since start
  uint64_t rejected_packets = 0;                     // undecodable packets (skipped) and impossible lengths
  uint64_t connections = 0;                          // successful connections of the state stream
};

class UrClient {
 public:
  using StateCallback = std::function<void(const ur::RobotState&, std::chrono::steady_clock::time_point)>;

  explicit UrClient(UrClientConfig config);
  ~UrClient();
  UrClient(const UrClient&) = delete;
  UrClient& operator=(const UrClient&) = delete;

  /// Called on the state thread for every decoded state (before waiters are woken); set before start().
  void setStateCallback(StateCallback callback) { callback_ = std::move(callback); }
  void start();
  void stop();

  UrClientStatus status() const;
  /// Waits until a state with sequence > `after` arrives (true) or timeout_s passes (false).
  bool waitForState(uint64_t after, double timeout_s) const;

  /// Sends one program on the URScript port (connect, send, close). Fails if the port cannot be reached.
  Status sendScript(const std::string& program) const;
  /// One dashboard command, its one-line reply (the connection is kept and re-opened when needed).
  Result<std::string> dashboard(const std::string& command);

  const UrClientConfig& config() const { return config_; }

 private:
  void stateLoop();
  void session(int fd);
  Status rtdeHandshake(int fd, ur::rtde::Recipe& recipe, ur::rtde::StreamFramer& framer);
  void publishState(const ur::RobotState& state);
  void setDisconnected(const std::string& reason);
  void log(const std::string& level, const std::string& message) const;
  bool sleepInterruptible(double seconds);

  UrClientConfig config_;
  StateCallback callback_;
  std::atomic<bool> running_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  mutable std::condition_variable cv_;
  UrClientStatus status_;
  int state_fd_ = -1;

  std::mutex dashboard_mutex_;
  int dashboard_fd_ = -1;
  std::string dashboard_buffer_;
};

/// A TCP connection to ip:port within timeout_s (non-blocking connect); the error names the address and reason.
Result<int> connectTcp(const std::string& ip, int port, double timeout_s);

}  // namespace leaf_probe
