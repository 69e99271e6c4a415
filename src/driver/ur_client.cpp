#include "leaf_probe/driver/ur_client.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <iostream>

#include "leaf_probe/robot/ur_socket.h"

namespace leaf_probe {
namespace {

using Clock = std::chrono::steady_clock;

int millis(double seconds) { return static_cast<int>(std::ceil(std::max(0.0, seconds) * 1000.0)); }

std::string address(const std::string& ip, int port) { return ip + ":" + std::to_string(port); }

}  // namespace

Result<UrStateInterface> parseStateInterface(const std::string& name) {
  if (name == "realtime") return UrStateInterface::kRealtime;
  if (name == "rtde") return UrStateInterface::kRtde;
  return Error{"state interface '" + name + "' is neither 'realtime' nor 'rtde'"};
}

Result<int> connectTcp(const std::string& ip, int port, double timeout_s) {
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  if (port <= 0 || port > 65535) return Error{"port " + std::to_string(port) + " is not a TCP port"};
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (::inet_pton(AF_INET, ip.c_str(), &addr.sin_addr) != 1) return Error{"'" + ip + "' is not an IPv4 address"};
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return Error{std::string("socket: ") + std::strerror(errno)};
  const int flags = ::fcntl(fd, F_GETFL, 0);
  ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  int rc = ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  if (rc != 0 && errno != EINPROGRESS) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return Error{"cannot connect to " + address(ip, port) + ": " + why};
  }
  if (rc != 0) {
    pollfd pfd{fd, POLLOUT, 0};
    rc = ::poll(&pfd, 1, millis(timeout_s));
    if (rc == 0) {
      ::close(fd);
      return Error{"cannot connect to " + address(ip, port) + ": no answer within " + std::to_string(timeout_s) +
                   " s (wrong IP, or the robot is off the network)"};
    }
    int err = 0;
    socklen_t len = sizeof(err);
    ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
    if (rc < 0 || err != 0) {
      ::close(fd);
      return Error{"cannot connect to " + address(ip, port) + ": " + std::strerror(err ? err : errno)};
    }
  }
  ::fcntl(fd, F_SETFL, flags);
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  return fd;
}

UrClient::UrClient(UrClientConfig config) : config_(std::move(config)) { status_.reason = "not started"; }

UrClient::~UrClient() { stop(); }

void UrClient::log(const std::string& level, const std::string& message) const {
  if (config_.log) {
    config_.log(level, message);
  } else {
    std::cerr << "[" << level << "] ur_client: " << message << std::endl;
  }
}

void UrClient::start() {
  if (running_.exchange(true)) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    status_.reason = "connecting";
  }
  thread_ = std::thread(&UrClient::stateLoop, this);
}

void UrClient::stop() {
  if (running_.exchange(false)) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (state_fd_ >= 0) ::shutdown(state_fd_, SHUT_RDWR);
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  std::lock_guard<std::mutex> lock(dashboard_mutex_);
  if (dashboard_fd_ >= 0) ::close(dashboard_fd_);
  dashboard_fd_ = -1;
}

UrClientStatus UrClient::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

bool UrClient::waitForState(uint64_t after, double timeout_s) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] {
    return status_.sequence > after || !running_;
  }) && status_.sequence > after;
}

bool UrClient::sleepInterruptible(double seconds) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return !running_; });
  return running_;
}

void UrClient::setDisconnected(const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const bool was = status_.connected;
    status_.connected = false;
    status_.reason = reason;
    if (was) log("error", "robot connection lost (state stream): " + reason);
  }
  cv_.notify_all();
}

void UrClient::publishState(const ur::RobotState& state) {
  const auto now = Clock::now();
  if (callback_) callback_(state, now);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    status_.state = state;
    status_.received = now;
    ++status_.sequence;
  }
  cv_.notify_all();
}

void UrClient::stateLoop() {
  const bool rtde = config_.state_interface == UrStateInterface::kRtde;
  const int port = rtde ? config_.rtde_port : config_.realtime_port;
  double backoff = config_.reconnect_min_s;
  std::string last_error;
  while (running_) {
    auto fd = connectTcp(config_.robot_ip, port, config_.connect_timeout_s);
    if (!fd) {
      if (fd.error() != last_error)
        log("error", fd.error() + "; retrying every <= " + std::to_string(config_.reconnect_max_s) + " s");
      last_error = fd.error();
      setDisconnected(fd.error());
      if (!sleepInterruptible(backoff)) break;
      backoff = std::min(2.0 * backoff, config_.reconnect_max_s);
      continue;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      state_fd_ = *fd;
    }
    const uint64_t before = status().sequence;
    session(*fd);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      state_fd_ = -1;
      ::close(*fd);
    }
    if (status().sequence > before) {
      backoff = config_.reconnect_min_s;
      last_error.clear();
    }
    if (!running_) break;
    if (!sleepInterruptible(backoff)) break;
    backoff = std::min(2.0 * backoff, config_.reconnect_max_s);
  }
  setDisconnected("stopped");
}

Status UrClient::rtdeHandshake(int fd, ur::rtde::Recipe& recipe, ur::rtde::StreamFramer& framer) {
  namespace rtde = ur::rtde;
  auto request = [&](const std::vector<uint8_t>& bytes, uint8_t type) -> Result<rtde::Package> {
    if (!ur::sendAll(fd, bytes.data(), bytes.size())) return Error{"RTDE: send failed"};
    const auto deadline = Clock::now() + std::chrono::duration<double>(config_.receive_timeout_s * 4.0);
    std::vector<rtde::Package> packages;
    while (Clock::now() < deadline && running_) {
      pollfd pfd{fd, POLLIN, 0};
      if (::poll(&pfd, 1, 10) <= 0) continue;
      uint8_t chunk[4096];
      const ssize_t n = ::recv(fd, chunk, sizeof(chunk), 0);
      if (n <= 0) return Error{"RTDE: connection closed during the handshake"};
      if (auto s = framer.feed(chunk, static_cast<size_t>(n), packages); !s) return Error{s.error()};
      for (auto& p : packages) {
        if (p.type == type) return p;
        if (p.type == rtde::kTextMessage) log("warn", "RTDE controller message: " + rtde::textMessage(p));
      }
      packages.clear();
    }
    return Error{"RTDE: no reply to request '" + std::string(1, static_cast<char>(type)) + "'"};
  };
  auto version = request(rtde::requestProtocolVersion(rtde::kProtocolVersion), rtde::kRequestProtocolVersion);
  if (!version) return Error{version.error()};
  if (version->payload.size() != 1 || version->payload[0] != 1) {
    return Error{"RTDE: the controller refused protocol version 2 (software older than 3.5?)"};
  }
  const auto& names = rtde::outputVariables();
  auto setup = request(rtde::setupOutputs(config_.rtde_frequency_hz, names), rtde::kSetupOutputs);
  if (!setup) return Error{setup.error()};
  auto parsed = rtde::parseSetupOutputsReply(*setup, names);
  if (!parsed) return Error{parsed.error()};
  recipe = *parsed;
  auto started = request(rtde::startPackage(), rtde::kStart);
  if (!started) return Error{started.error()};
  if (started->payload.size() != 1 || started->payload[0] != 1) return Error{"RTDE: the controller refused to start"};
  return Status::Ok();
}

void UrClient::session(int fd) {
  const bool rtde = config_.state_interface == UrStateInterface::kRtde;
  const std::string where = address(config_.robot_ip, rtde ? config_.rtde_port : config_.realtime_port);
  ur::realtime::StreamFramer rt_framer;
  ur::rtde::StreamFramer rtde_framer;
  ur::rtde::Recipe recipe;
  if (rtde) {
    if (auto s = rtdeHandshake(fd, recipe, rtde_framer); !s) {
      log("error", s.error());
      setDisconnected(s.error());
      return;
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    status_.connected = true;
    status_.reason = "";
    ++status_.connections;
  }
  log("info", std::string("state stream connected (") + (rtde ? "RTDE" : "real-time") + ", " + where + ")");
  std::vector<std::vector<uint8_t>> packets;
  std::vector<ur::rtde::Package> packages;
  uint64_t rejected_logged = 0;
  auto reject = [&](const std::string& why) {
    uint64_t count;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      count = ++status_.rejected_packets;
    }
    if (count > rejected_logged * 2) {  // 1, 2, 4, 8, ... so garbage does not flood the log
      log("warn", "rejected state packet from " + where + " (" + std::to_string(count) + " so far): " + why);
      rejected_logged = count;
    }
  };
  uint8_t chunk[8192];
  while (running_) {
    pollfd pfd{fd, POLLIN, 0};
    const int r = ::poll(&pfd, 1, millis(config_.receive_timeout_s));
    if (r < 0 && errno == EINTR) continue;
    if (r == 0) {
      setDisconnected("no state from " + where + " for " + std::to_string(config_.receive_timeout_s) + " s");
      return;
    }
    const ssize_t n = r < 0 ? -1 : ::recv(fd, chunk, sizeof(chunk), 0);
    if (n <= 0) {
      setDisconnected("connection to " + where + " closed" + (n < 0 ? std::string(": ") + std::strerror(errno) : ""));
      return;
    }
    if (!rtde) {
      packets.clear();
      const Status s = rt_framer.feed(chunk, static_cast<size_t>(n), packets);
      for (const auto& p : packets) {
        auto state = ur::realtime::decodePacket(p.data(), p.size());
        if (state) {
          publishState(*state);
        } else {
          reject(state.error());
        }
      }
      if (!s) {
        reject(s.error());
        setDisconnected(s.error() + "; reconnecting");
        return;
      }
    } else {
      packages.clear();
      const Status s = rtde_framer.feed(chunk, static_cast<size_t>(n), packages);
      for (const auto& p : packages) {
        if (p.type == ur::rtde::kTextMessage) {
          log("warn", "RTDE controller message: " + ur::rtde::textMessage(p));
          continue;
        }
        auto state = ur::rtde::decodeDataPackage(p, recipe);
        if (state) {
          publishState(*state);
        } else {
          reject(state.error());
        }
      }
      if (!s) {
        reject(s.error());
        setDisconnected(s.error() + "; reconnecting");
        return;
      }
    }
  }
}

Status UrClient::sendScript(const std::string& program) const {
  auto fd = connectTcp(config_.robot_ip, config_.urscript_port, config_.connect_timeout_s);
  if (!fd) return Error{"URScript: " + fd.error()};
  const bool ok = ur::sendAll(*fd, program.data(), program.size());
  const std::string why = ok ? "" : std::strerror(errno);
  ::shutdown(*fd, SHUT_WR);
  ::close(*fd);
  if (!ok) return Error{"URScript: sending to " + address(config_.robot_ip, config_.urscript_port) + " failed: " + why};
  return Status::Ok();
}

Result<std::string> UrClient::dashboard(const std::string& command) {
  std::lock_guard<std::mutex> lock(dashboard_mutex_);
  const std::string where = address(config_.robot_ip, config_.dashboard_port);
  auto readLine = [&](std::string& line) -> Status {
    const auto deadline = Clock::now() + std::chrono::duration<double>(config_.dashboard_timeout_s);
    while (true) {
      const size_t nl = dashboard_buffer_.find('\n');
      if (nl != std::string::npos) {
        line = dashboard_buffer_.substr(0, nl);
        dashboard_buffer_.erase(0, nl + 1);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        return Status::Ok();
      }
      if (dashboard_buffer_.size() > 4096) return Error{"dashboard " + where + " answers garbage (no line end)"};
      const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
      if (left <= 0.0)
        return Error{"dashboard " + where + ": no reply within " + std::to_string(config_.dashboard_timeout_s) + " s"};
      pollfd pfd{dashboard_fd_, POLLIN, 0};
      if (::poll(&pfd, 1, millis(left)) <= 0) continue;
      char chunk[1024];
      const ssize_t n = ::recv(dashboard_fd_, chunk, sizeof(chunk), 0);
      if (n <= 0) return Error{"dashboard " + where + " closed the connection"};
      dashboard_buffer_.append(chunk, static_cast<size_t>(n));
    }
  };
  auto closeDashboard = [&] {
    if (dashboard_fd_ >= 0) ::close(dashboard_fd_);
    dashboard_fd_ = -1;
    dashboard_buffer_.clear();
  };
  std::string error;
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (dashboard_fd_ < 0) {
      auto fd = connectTcp(config_.robot_ip, config_.dashboard_port, config_.connect_timeout_s);
      if (!fd) return Error{"dashboard: " + fd.error()};
      dashboard_fd_ = *fd;
      std::string greeting;
      if (auto s = readLine(greeting); !s) {
        error = s.error();
        closeDashboard();
        continue;
      }
      if (greeting.find("Connected") == std::string::npos) {
        closeDashboard();
        return Error{"dashboard " + where + " greeted with '" + greeting.substr(0, 80) +
                     "', not the UR dashboard server"};
      }
    }
    const std::string line = command + "\n";
    std::string reply;
    if (!ur::sendAll(dashboard_fd_, line.data(), line.size())) {
      error = "dashboard " + where + ": send failed";
      closeDashboard();
      continue;
    }
    if (auto s = readLine(reply); !s) {
      error = s.error();
      closeDashboard();
      continue;
    }
    return reply;
  }
  return Error{error};
}

}  // namespace leaf_probe
