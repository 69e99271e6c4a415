#include "leaf_probe/fake_ur/fake_ur_controller.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <iostream>
#include <list>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/fake_ur/fake_ur_protocol.h"
#include "leaf_probe/fake_ur/fake_ur_script.h"
#include "leaf_probe/robot/ur_socket.h"

namespace leaf_probe {
namespace {

constexpr int kPollTimeoutMs = 2;         // client loops: how often they look for a new control tick
constexpr int kAcceptPollTimeoutMs = 50;  // listeners: how often they look at the stop flag
constexpr size_t kMaxLogLines = 100;
constexpr int kListenBacklog = 64;                 // pending connections per port before the kernel drops SYNs
constexpr size_t kMaxScriptBytes = 1 << 20;        // a client that sends more without a newline is dropped
constexpr double kDefaultJointAcceleration = 1.4;  // URScript movej defaults (rad/s^2, rad/s)
constexpr double kDefaultJointSpeed = 1.05;
constexpr double kDefaultToolAcceleration = 1.2;  // movel defaults (m/s^2, m/s)
constexpr double kDefaultToolSpeed = 0.25;
constexpr double kDefaultServoTimeS = 0.008;
constexpr double kDefaultStopAcceleration = 2.0;
const char* kDashboardGreeting = "Connected: Universal Robots Dashboard Server\n";
const char* kPolyscopeVersion = "URSoftware 3.15.7.106331 (Jun 28 2021)";
constexpr uint32_t kControllerVersion[4] = {3, 15, 7, 106331};
constexpr uint8_t kRtdeWarningLevel = 2;  // RTDE text message levels: 0 exception, 1 error, 2 warning, 3 info

bool sendText(int fd, const std::string& text) { return ur::sendAll(fd, text.data(), text.size()); }

/// Waits up to timeout_ms for data; returns bytes read (0 = nothing yet), -1 on close or error.
ssize_t receiveSome(int fd, std::string& buffer, int timeout_ms) {
  pollfd pfd{fd, POLLIN, 0};
  const int r = ::poll(&pfd, 1, timeout_ms);
  if (r < 0) return errno == EINTR ? 0 : -1;
  if (r == 0) return 0;
  char chunk[4096];
  const ssize_t n = ::recv(fd, chunk, sizeof(chunk), 0);
  if (n <= 0) return -1;
  buffer.append(chunk, static_cast<size_t>(n));
  return n;
}

Result<int> listenOn(const std::string& address, int port, int& bound_port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return Error{std::string("socket: ") + std::strerror(errno)};
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (::inet_pton(AF_INET, address.c_str(), &addr.sin_addr) != 1) {
    ::close(fd);
    return Error{"bad bind address '" + address + "'"};
  }
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 || ::listen(fd, kListenBacklog) != 0) {
    const std::string reason = std::strerror(errno);
    ::close(fd);
    return Error{"cannot listen on " + address + ":" + std::to_string(port) + ": " + reason};
  }
  socklen_t len = sizeof(addr);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  bound_port = ntohs(addr.sin_port);
  return fd;
}

Eigen::Matrix<double, 6, 1> poseVector(const Isometry& T) {
  Eigen::Matrix<double, 6, 1> v;
  const Eigen::AngleAxisd aa(T.linear());
  v.head<3>() = T.translation();
  v.tail<3>() = aa.axis() * aa.angle();
  return v;
}

Isometry poseFromVector(const std::vector<double>& p) {
  Isometry T = Isometry::Identity();
  T.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  const Eigen::Vector3d r(p[3], p[4], p[5]);
  const double angle = r.norm();
  if (angle > 1e-12) T.linear() = Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
  return T;
}

JointVector jointsOf(const UrScriptValue& v) {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i) q[i] = v.numbers[i];
  return q;
}

/// Cuts a byte stream into programs: a "def ...:" block up to its "end", or one line.
class ScriptFramer {
 public:
  /// Appends bytes; returns complete programs. Sets `overflow` if a client sends an endless line.
  std::vector<std::string> feed(const std::string& bytes, bool& overflow) {
    buffer_ += bytes;
    std::vector<std::string> programs;
    size_t newline;
    while ((newline = buffer_.find('\n')) != std::string::npos) {
      std::string line = buffer_.substr(0, newline);
      buffer_.erase(0, newline + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      const std::string trimmed = trim(line);
      if (block_.empty()) {
        if (trimmed.empty()) continue;
        if (trimmed.rfind("def ", 0) == 0 || trimmed.rfind("sec ", 0) == 0) {
          block_ = line + "\n";
        } else {
          programs.push_back(line + "\n");
        }
      } else {
        block_ += line + "\n";
        if (trimmed == "end") {
          programs.push_back(block_);
          block_.clear();
        }
      }
    }
    overflow = buffer_.size() + block_.size() > kMaxScriptBytes;
    return programs;
  }

 private:
  static std::string trim(const std::string& s) {
    const size_t b = s.find_first_not_of(" \t\r");
    const size_t e = s.find_last_not_of(" \t\r");
    return b == std::string::npos ? "" : s.substr(b, e - b + 1);
  }
  std::string buffer_;
  std::string block_;
};

struct RtdeRecipe {
  std::vector<std::string> names;
  std::vector<RtdeType> types;
  double frequency_hz = rtde::kMaxFrequencyHz;
  double phase = 0.0;
};

/// One RTDE connection: the protocol version agreed, the recipes set up, and where the output stream stands.
struct RtdeSession {
  std::string buffer;  // bytes received that do not make a whole package yet
  int version = 1;
  std::map<uint8_t, RtdeRecipe> outputs;
  std::set<uint8_t> inputs;
  uint8_t next_recipe = 1;
  bool streaming = false;
  uint64_t last_tick = 0;  // the control tick last streamed
};

/// Sends one RTDE package; false when the client is gone.
bool sendRtdePackage(int fd, uint8_t type, const std::vector<uint8_t>& payload) {
  const auto package = rtdePackage(type, payload);
  return ur::sendAll(fd, package.data(), package.size());
}

/// A recipe's variable names (comma-separated).
std::vector<std::string> splitRtdeNames(const std::string& s) {
  std::vector<std::string> names;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) names.push_back(item);
  return names;
}

}  // namespace

void setPortBase(FakeUrControllerConfig& config, int base) {
  config.urscript_port = base;
  config.realtime_port = base + 1;
  config.rtde_port = base + 2;
  config.dashboard_port = base - 3;
}

void useUrKinematics(FakeUrControllerConfig& config, const DhParameters& dh) {
  auto kinematics = std::make_shared<const UrKinematics>(dh);
  JointLimits limits;
  limits.lower = config.arm.lower_limit_rad;
  limits.upper = config.arm.upper_limit_rad;
  config.forward_kinematics = [kinematics](const JointVector& q) { return kinematics->forward(q); };
  config.inverse_kinematics = [kinematics, limits](const Isometry& T,
                                                   const JointVector& seed) -> std::optional<JointVector> {
    auto solutions = kinematics->inverse(T, limits);
    if (!solutions) return std::nullopt;
    return nearestSolution(*solutions, seed);
  };
}

Result<FakeUrControllerConfig> loadFakeUrControllerConfig(const YAML::Node& node, const std::string& file) {
  FakeUrControllerConfig c;
  YamlReader r(node, file, "fake_ur_controller");
  r.read("bind_address", c.bind_address);
  if (r.has("port_base")) {
    int base = 30002;
    r.read("port_base", base, 3, 65532);
    setPortBase(c, base);
  }
  r.read("urscript_port", c.urscript_port, 0, 65535);
  r.read("realtime_port", c.realtime_port, 0, 65535);
  r.read("rtde_port", c.rtde_port, 0, 65535);
  r.read("dashboard_port", c.dashboard_port, 0, 65535);
  r.read("control_rate_hz", c.control_rate_hz, 1.0, 1000.0);
  r.read("movel_reach_m", c.movel_reach_m, 0.1, 5.0);
  r.read("time_scale", c.time_scale, 0.01, 100.0);
  int max_clients = static_cast<int>(c.max_clients_per_port);
  r.read("max_clients_per_port", max_clients, 1, 64);
  c.max_clients_per_port = static_cast<size_t>(max_clients);
  std::array<double, kNumJoints> speed{}, initial{};
  for (int i = 0; i < kNumJoints; ++i) {
    speed[i] = c.arm.max_speed_rad_s[i];
    initial[i] = c.arm.initial_q[i];
  }
  r.read("max_joint_speed_rad_s", speed);
  r.read("initial_q_rad", initial);
  for (int i = 0; i < kNumJoints; ++i) {
    if (!(speed[i] > 0.0)) r.fail("max_joint_speed_rad_s", "every speed must be positive");
    c.arm.max_speed_rad_s[i] = speed[i];
    c.arm.initial_q[i] = initial[i];
  }
  r.read("max_joint_acceleration_rad_s2", c.arm.max_acceleration_rad_s2, 0.01, 100.0);
  r.read("protective_stop_deceleration_rad_s2", c.arm.protective_stop_deceleration_rad_s2, 0.01, 1000.0);
  if (auto s = r.finish(); !s) return Error{s.error()};
  return c;
}

struct FakeUrController::Impl {
  FakeUrControllerConfig config;
  std::atomic<bool> running{true};
  std::atomic<bool> streams_paused{false};  // test hook: connections stay open, no state packets
  std::thread control_thread;
  std::vector<std::thread> listener_threads;
  int listen_fds[4] = {-1, -1, -1, -1};
  int ports[4] = {0, 0, 0, 0};

  mutable std::mutex mutex;  // arm, program, log, tick
  std::condition_variable tick_cv;
  uint64_t tick = 0;
  FakeUrArm arm;
  FakeUrArmState reported;  // arm.state() as the encoders read it (updated every tick)
  std::mt19937 encoder_rng;
  UrStateExtras extras;
  std::deque<std::string> log_lines;

  // Program execution.
  std::deque<UrScriptCommand> program;
  std::string program_name;
  bool program_named = false;
  Isometry T_flange_tcp = Isometry::Identity();  // set_tcp
  std::vector<UrScriptCommand> last_program;
  bool program_active = false;
  bool paused = false;
  bool command_started = false;
  double wait_until_s = 0.0;
  bool brake_before_start = false;

  // Every client connection has its thread; a finished one marks itself done and is joined (its stack released) by
  // the listener of its port, so connections do not accumulate threads or address space.
  struct Client {
    FakeUrPort kind;
    int fd;
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  mutable std::mutex clients_mutex;
  std::set<int> client_fds;
  std::list<Client> clients;

  explicit Impl(const FakeUrControllerConfig& c) : config(c), arm(c.arm), encoder_rng(c.encoder_seed) {
    updateReportedLocked();
  }

  // ---- encoders (called with mutex held) ----
  /// Reported = true + offset + noise; the targets as commanded (true target + offset).
  void updateReportedLocked() {
    reported = arm.state();
    reported.q_actual += config.encoder_offset_rad;
    reported.q_target += config.encoder_offset_rad;
    if (config.encoder_noise_rad > 0.0) {
      std::normal_distribution<double> noise(0.0, config.encoder_noise_rad);
      for (int i = 0; i < kNumJoints; ++i) reported.q_actual[i] += noise(encoder_rng);
    }
  }
  /// A joint command in the reported frame to where the arm really goes.
  JointVector trueTarget(const JointVector& commanded) const { return commanded - config.encoder_offset_rad; }

  void log(const std::string& level, const std::string& message) {
    const std::string line = "[" + level + "] fake_ur_controller: " + message;
    {
      std::lock_guard<std::mutex> lock(mutex);
      log_lines.push_back(line);
      while (log_lines.size() > kMaxLogLines) log_lines.pop_front();
    }
    if (config.log) {
      config.log(line);
    } else {
      std::cerr << line << std::endl;
    }
  }
  void logLocked(const std::string& level, const std::string& message) {
    const std::string line = "[" + level + "] fake_ur_controller: " + message;
    log_lines.push_back(line);
    while (log_lines.size() > kMaxLogLines) log_lines.pop_front();
    if (config.log) {
      config.log(line);
    } else {
      std::cerr << line << std::endl;
    }
  }

  // ---- program execution (called with mutex held) ----
  void abortProgramLocked(const std::string& why) {
    if (program_active) logLocked("info", "program '" + program_name + "' stopped: " + why);
    program.clear();
    program_active = false;
    paused = false;
    command_started = false;
  }

  Status startCommandLocked(const UrScriptCommand& c) {
    const double now = arm.state().time_s;
    const std::string& f = c.function;
    if (f == "movej") {
      return arm.moveJ(trueTarget(jointsOf(*c.arg("q", 0))), c.number("a", 1, kDefaultJointAcceleration),
                       c.number("v", 2, kDefaultJointSpeed), c.number("t", 3, 0.0));
    }
    if (f == "movel" || f == "movep") {
      const UrScriptValue& target = *c.arg("pose", 0);
      JointVector q = jointsOf(target);
      if (target.is_pose) {
        if (!config.inverse_kinematics)
          return Error{f + " with a pose target needs inverse kinematics (not configured)"};
        auto solution = config.inverse_kinematics(poseFromVector(target.numbers), reported.q_actual);
        if (!solution) return Error{f + ": pose unreachable"};
        q = *solution;
      }
      const double reach = config.movel_reach_m;
      return arm.moveJ(trueTarget(q), c.number("a", 1, kDefaultToolAcceleration) / reach,
                       c.number("v", 2, kDefaultToolSpeed) / reach, c.number("t", 3, 0.0));
    }
    if (f == "servoj") {
      const double t = c.number("t", 3, kDefaultServoTimeS);
      wait_until_s = now + t;
      return arm.servoJ(trueTarget(jointsOf(*c.arg("q", 0))), t);
    }
    if (f == "speedj") {
      const double t = c.number("t", 2, 0.0);
      wait_until_s = now + t;
      return arm.speedJ(jointsOf(*c.arg("qd", 0)), c.number("a", 1, kDefaultJointAcceleration), t);
    }
    if (f == "stopj" || f == "stopl") {
      arm.stopJ(c.number("a", 0, kDefaultStopAcceleration));
      return Status::Ok();
    }
    if (f == "sleep") {
      wait_until_s = now + std::max(0.0, c.number("t", 0, 0.0));
      return Status::Ok();
    }
    if (f == "sync") {
      wait_until_s = now;
      return Status::Ok();
    }
    if (f == "set_tcp") {
      T_flange_tcp = poseFromVector(c.arg("pose", 0)->numbers);
      return Status::Ok();
    }
    if (f == "set_payload" || f.rfind("set_", 0) == 0) {
      logLocked("info", f + ": accepted, no effect in simulation");
      return Status::Ok();
    }
    if (f == "textmsg") {
      const UrScriptValue* v = c.arg("s1", 0);
      logLocked("info", "textmsg: " + (v ? v->text : std::string()));
      return Status::Ok();
    }
    return Error{"unsupported function '" + f + "'"};
  }

  bool commandDoneLocked(const UrScriptCommand& c) const {
    const std::string& f = c.function;
    const double now = arm.state().time_s;
    if (f == "movej" || f == "movel" || f == "movep" || f == "stopj" || f == "stopl") return !arm.state().moving;
    return now >= wait_until_s - 1e-9;
  }

  void advanceProgramLocked() {
    if (!program_active || paused) return;
    if (!arm.canMove()) return abortProgramLocked("robot cannot move");
    while (!program.empty()) {
      if (!command_started) {
        if (brake_before_start) {
          if (arm.state().moving) return;  // let the previous program's motion come to rest first
          brake_before_start = false;
        }
        if (auto s = startCommandLocked(program.front()); !s) {
          logLocked("error", "line " + std::to_string(program.front().line) + ": " + s.error());
          return abortProgramLocked("runtime error");
        }
        command_started = true;
      }
      if (!commandDoneLocked(program.front())) return;
      program.pop_front();
      command_started = false;
    }
    program_active = false;
    // Streamed single statements (servoj at 125 Hz) would flood the log; named programs are worth a line.
    if (program_named) logLocked("info", "program '" + program_name + "' finished");
  }

  Status submitLocked(const std::string& text) {
    auto parsed = parseUrScript(text);
    if (!parsed) {
      logLocked("error", "URScript rejected: " + parsed.error());
      return Error{parsed.error()};
    }
    std::string reason;
    if (!arm.canMove(&reason)) {
      logLocked("error", "URScript refused: " + reason);
      return Error{"refused: " + reason};
    }
    // A streamed servoj/speedj replaces the previous target without braking; any other program first brings the
    // previous motion to rest, as the controller does when a new program replaces a running one.
    const bool streaming = parsed->commands.size() == 1 &&
                           (parsed->commands[0].function == "servoj" || parsed->commands[0].function == "speedj");
    if (arm.state().moving && !streaming) {
      arm.stopJ(config.arm.max_acceleration_rad_s2);
      brake_before_start = true;
    }
    program.assign(parsed->commands.begin(), parsed->commands.end());
    last_program = parsed->commands;
    program_name = parsed->name.empty() ? parsed->commands[0].function : parsed->name;
    program_named = !parsed->name.empty();
    program_active = true;
    paused = false;
    command_started = false;
    advanceProgramLocked();
    return Status::Ok();
  }

  void controlLoop() {
    using Clock = std::chrono::steady_clock;
    // Each tick steps 1/rate s of simulated time; time_scale > 1 runs the ticks faster than wall time.
    const auto period = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(1.0 / (config.control_rate_hz * config.time_scale)));
    auto next = Clock::now();
    while (running) {
      next += period;
      std::this_thread::sleep_until(next);                         // the simulated controller's clock, not a test wait
      if (Clock::now() - next > 10 * period) next = Clock::now();  // after a stall, do not race to catch up
      std::unique_lock<std::mutex> lock(mutex);
      if (config.may_advance && !config.may_advance(arm.state().time_s + 1.0 / config.control_rate_hz)) {
        ++tick;  // the streams send the held state again; the clock stands
        tick_cv.notify_all();
        continue;
      }
      arm.step(1.0 / config.control_rate_hz);
      if (arm.state().safety_mode == UrSafetyMode::kProtectiveStop && program_active) {
        abortProgramLocked("protective stop");
      }
      advanceProgramLocked();
      updateReportedLocked();
      const FakeUrArmState& s = reported;  // the controller's TCP pose is computed from its encoders
      if (config.forward_kinematics) {
        const Isometry T = config.forward_kinematics(s.q_actual) * T_flange_tcp;
        const Eigen::Matrix<double, 6, 1> pose = poseVector(T);
        extras.tcp_speed = (pose - extras.tcp_pose) * config.control_rate_hz;
        extras.tcp_speed.tail<3>().setZero();  // rotation-vector differences are not angular velocities
        extras.tcp_pose = pose;
      }
      extras.program_running = program_active && !paused;
      ++tick;
      // Time first, then the state at that time (as a simulator publishes /clock before the data of the step): a
      // client that reads the state packet then usually finds the clock already at the packet's time.
      if (config.on_tick) {
        const FakeUrArmState snapshot = arm.state();
        lock.unlock();
        config.on_tick(snapshot);
      }
      tick_cv.notify_all();
    }
  }

  // ---- clients ----
  void serveClient(FakeUrPort kind, int fd, std::shared_ptr<std::atomic<bool>> done) {
    serveConnection(kind, fd);
    *done = true;
  }

  /// Joins the threads of finished connections (all of them when `all`).
  void reapClients(bool all) {
    std::list<Client> finished;
    {
      std::lock_guard<std::mutex> lock(clients_mutex);
      for (auto it = clients.begin(); it != clients.end();) {
        if (all || *it->done) {
          auto next = std::next(it);
          finished.splice(finished.end(), clients, it);
          it = next;
        } else {
          ++it;
        }
      }
    }
    for (auto& c : finished) {
      if (c.thread.joinable()) c.thread.join();
    }
  }

  size_t clientsOn(FakeUrPort kind) const {
    size_t n = 0;
    for (const auto& c : clients) n += (c.kind == kind && !*c.done) ? 1 : 0;
    return n;
  }

  void serveConnection(FakeUrPort kind, int fd) {
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    switch (kind) {
      case FakeUrPort::kUrScript:
        serveScript(fd, false);
        break;
      case FakeUrPort::kRealtime:
        serveScript(fd, true);
        break;
      case FakeUrPort::kRtde:
        serveRtde(fd);
        break;
      case FakeUrPort::kDashboard:
        serveDashboard(fd);
        break;
    }
    {
      std::lock_guard<std::mutex> lock(clients_mutex);
      client_fds.erase(fd);
      ::close(fd);
    }
  }

  void handleScriptBytes(const std::string& bytes, ScriptFramer& framer, bool& alive) {
    bool overflow = false;
    for (const auto& text : framer.feed(bytes, overflow)) {
      std::lock_guard<std::mutex> lock(mutex);
      submitLocked(text);
    }
    if (overflow) {
      log("error", "client sent more than 1 MiB without completing a program; connection closed");
      alive = false;
    }
  }

  // 30002 accepts programs; 30003 also streams the state packet every control tick.
  void serveScript(int fd, bool stream_state) {
    ScriptFramer framer;
    uint64_t last_tick = 0;
    bool alive = true;
    while (running && alive) {
      std::string bytes;
      // The state stream waits on the control tick (not on a poll period), so a packet leaves as soon as its tick
      // is computed; incoming script bytes are read without blocking in between.
      if (receiveSome(fd, bytes, stream_state ? 0 : kPollTimeoutMs) < 0) break;
      if (!bytes.empty()) handleScriptBytes(bytes, framer, alive);
      if (!stream_state) continue;
      std::vector<uint8_t> packet;
      {
        std::unique_lock<std::mutex> lock(mutex);
        tick_cv.wait_for(lock, std::chrono::milliseconds(kPollTimeoutMs),
                         [&] { return tick != last_tick || !running; });
        if (tick == last_tick) continue;
        last_tick = tick;
        if (streams_paused) continue;
        packet = encodeRealtimePacket(reported, extras);
      }
      if (!ur::sendAll(fd, packet.data(), packet.size())) break;
    }
  }

  void sendRtdeText(int fd, int version, const std::string& message) {
    std::vector<uint8_t> payload;
    const std::string source = "fake_ur_controller";
    if (version >= 2) {
      putU8(payload, static_cast<uint8_t>(std::min<size_t>(message.size(), 255)));
      payload.insert(payload.end(), message.begin(), message.begin() + std::min<size_t>(message.size(), 255));
      putU8(payload, static_cast<uint8_t>(source.size()));
      payload.insert(payload.end(), source.begin(), source.end());
      putU8(payload, kRtdeWarningLevel);
    } else {
      putU8(payload, kRtdeWarningLevel);
      payload.insert(payload.end(), message.begin(), message.end());
    }
    const auto package = rtdePackage(rtde::kTextMessage, payload);
    ur::sendAll(fd, package.data(), package.size());
  }

  /// The RTDE port: answers the client's requests and, once it has started its outputs, streams them on the control
  /// ticks.
  void serveRtde(int fd) {
    RtdeSession session;
    while (running) {
      if (receiveSome(fd, session.buffer, kPollTimeoutMs) < 0) break;
      if (!handleRtdePackages(fd, session)) break;
      if (!session.streaming) continue;
      if (!streamRtdeOutputs(fd, session)) break;
    }
  }

  /// Answers every whole package in the session's buffer; false when the connection is to close (a malformed
  /// package, or a reply that could not be sent).
  bool handleRtdePackages(int fd, RtdeSession& session) {
    std::string& buffer = session.buffer;
    bool alive = true;
    while (buffer.size() >= rtde::kHeaderSize && alive) {
      const auto* b = reinterpret_cast<const uint8_t*>(buffer.data());
      const size_t size = (static_cast<size_t>(b[0]) << 8) | b[1];
      if (size < rtde::kHeaderSize) {
        log("error", "RTDE: malformed package (size " + std::to_string(size) + "); connection closed");
        return false;
      }
      if (buffer.size() < size) break;
      const uint8_t type = b[2];
      const std::string payload = buffer.substr(rtde::kHeaderSize, size - rtde::kHeaderSize);
      buffer.erase(0, size);
      alive = handleRtdePackage(fd, session, type, payload);
    }
    return alive;
  }

  /// One package from the client and its reply, if it has one; false when the reply could not be sent.
  bool handleRtdePackage(int fd, RtdeSession& session, uint8_t type, const std::string& payload) {
    const auto* p = reinterpret_cast<const uint8_t*>(payload.data());
    std::vector<uint8_t> out;
    switch (type) {
      case rtde::kRequestProtocolVersion: {
        const int requested = payload.size() >= 2 ? ((p[0] << 8) | p[1]) : -1;
        const bool accepted = requested == 1 || requested == 2;
        if (accepted) session.version = requested;
        putU8(out, accepted ? 1 : 0);
        return sendRtdePackage(fd, type, out);
      }
      case rtde::kGetUrControlVersion:
        for (uint32_t v : kControllerVersion) putU32(out, v);
        return sendRtdePackage(fd, type, out);
      case rtde::kControlPackageSetupOutputs:
        return sendRtdePackage(fd, type, setupRtdeOutputs(session, payload));
      case rtde::kControlPackageSetupInputs:
        return sendRtdePackage(fd, type, setupRtdeInputs(session, payload));
      case rtde::kControlPackageStart:
        session.streaming = !session.outputs.empty();
        if (!session.streaming) log("error", "RTDE: start without an output recipe");
        putU8(out, session.streaming ? 1 : 0);
        return sendRtdePackage(fd, type, out);
      case rtde::kControlPackagePause:
        session.streaming = false;
        putU8(out, 1);
        return sendRtdePackage(fd, type, out);
      case rtde::kTextMessage:
        // v2: uint8 length, message, uint8 length, source, uint8 level; v1: level, message.
        if (session.version >= 2 && !payload.empty()) {
          log("info", "RTDE client message: " + payload.substr(1, std::min<size_t>(p[0], payload.size() - 1)));
        } else if (!payload.empty()) {
          log("info", "RTDE client message: " + payload.substr(1));
        }
        return true;
      case rtde::kDataPackage:
        if (payload.empty() || !session.inputs.count(p[0])) {
          log("error", "RTDE: data package for an unknown input recipe");
          sendRtdeText(fd, session.version, "unknown input recipe");
        }
        return true;
      default:
        log("error", "RTDE: unknown package type " + std::to_string(type));
        sendRtdeText(fd, session.version, "unknown package type " + std::to_string(type));
        return true;
    }
  }

  /// The reply to a setup of outputs: the recipe's id (v2 only; 0 = refused) and the variables' types. The recipe is
  /// kept when every variable is known and its frequency lies in (0, 125] Hz.
  std::vector<uint8_t> setupRtdeOutputs(RtdeSession& session, const std::string& payload) {
    std::vector<uint8_t> out;
    RtdeRecipe recipe;
    size_t names_at = 0;
    if (session.version >= 2) {
      if (payload.size() < 8) {
        log("error", "RTDE: setup outputs without a frequency");
        putU8(out, 0);
        return out;
      }
      recipe.frequency_hz = readBigEndianDouble(reinterpret_cast<const uint8_t*>(payload.data()));
      names_at = 8;
    }
    recipe.names = splitRtdeNames(payload.substr(names_at));
    std::string types;
    bool ok = !recipe.names.empty();
    for (const auto& name : recipe.names) {
      const auto t = rtdeOutputType(name);
      types += (types.empty() ? "" : ",") + std::string(t ? toString(*t) : "NOT_FOUND");
      if (t) {
        recipe.types.push_back(*t);
      } else {
        ok = false;
        log("error", "RTDE: unknown output variable '" + name + "'");
      }
    }
    if (!(recipe.frequency_hz > 0.0 && recipe.frequency_hz <= rtde::kMaxFrequencyHz)) {
      log("error", "RTDE: output frequency " + std::to_string(recipe.frequency_hz) + " Hz outside (0, 125]");
      ok = false;
    }
    const uint8_t id = ok ? session.next_recipe++ : 0;
    if (ok) session.outputs[id] = recipe;
    if (session.version >= 2) putU8(out, id);
    out.insert(out.end(), types.begin(), types.end());
    return out;
  }

  /// The reply to a setup of inputs: the recipe's id (0 = refused: a variable unknown) and the variables' types. The
  /// inputs are accepted and ignored; only their recipe ids are kept, to check the data packages against.
  std::vector<uint8_t> setupRtdeInputs(RtdeSession& session, const std::string& payload) {
    std::vector<uint8_t> out;
    const auto names = splitRtdeNames(payload);
    std::string types;
    bool ok = !names.empty();
    for (const auto& name : names) {
      const auto t = rtdeInputType(name);
      types += (types.empty() ? "" : ",") + std::string(t ? toString(*t) : "NOT_FOUND");
      ok = ok && t.has_value();
    }
    const uint8_t id = ok ? session.next_recipe++ : 0;
    if (ok) session.inputs.insert(id);
    putU8(out, id);
    out.insert(out.end(), types.begin(), types.end());
    return out;
  }

  /// On a new control tick, the data package of every output recipe whose frequency falls due on it (built under the
  /// lock, sent after it); false when the client is gone.
  bool streamRtdeOutputs(int fd, RtdeSession& session) {
    std::vector<std::vector<uint8_t>> packages;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (tick == session.last_tick) return true;
      session.last_tick = tick;
      if (streams_paused) return true;
      for (auto& [id, recipe] : session.outputs) {
        recipe.phase += recipe.frequency_hz / config.control_rate_hz;
        if (recipe.phase < 1.0 - 1e-9) continue;
        recipe.phase -= 1.0;
        std::vector<uint8_t> payload;
        if (session.version >= 2) putU8(payload, id);
        for (size_t i = 0; i < recipe.names.size(); ++i) {
          appendRtdeValue(recipe.names[i], recipe.types[i], reported, extras, payload);
        }
        packages.push_back(rtdePackage(rtde::kDataPackage, payload));
      }
    }
    bool sent = true;
    for (const auto& package : packages) sent = sent && ur::sendAll(fd, package.data(), package.size());
    return sent;
  }

  std::string dashboardCommand(const std::string& raw, bool& quit) {
    std::string cmd = raw;
    while (!cmd.empty() && (cmd.back() == ' ' || cmd.back() == '\r')) cmd.pop_back();
    std::lock_guard<std::mutex> lock(mutex);
    const FakeUrArmState& s = arm.state();
    if (cmd == "robotmode") return "Robotmode: " + ur::robotModeName(s.robot_mode);
    if (cmd == "safetymode") return "Safetymode: " + ur::safetyModeName(s.safety_mode);
    if (cmd == "safetystatus") return "Safetystatus: " + ur::safetyModeName(s.safety_mode);
    if (cmd == "running") return std::string("Program running: ") + (program_active && !paused ? "true" : "false");
    if (cmd == "programState") {
      return std::string(program_active ? (paused ? "PAUSED " : "PLAYING ") : "STOPPED ") +
             (program_name.empty() ? "<unnamed>" : program_name);
    }
    if (cmd == "get loaded program") {
      return program_name.empty() ? "No program loaded" : "Loaded program: " + program_name;
    }
    if (cmd == "PolyscopeVersion") return kPolyscopeVersion;
    if (cmd == "play") {
      if (!arm.canMove()) return "Failed to execute: play";
      if (program_active && paused) {
        paused = false;
        command_started = false;  // restart the interrupted command from where the arm stopped
        return "Starting program";
      }
      if (last_program.empty()) return "Failed to execute: play";
      program.assign(last_program.begin(), last_program.end());
      program_active = true;
      command_started = false;
      brake_before_start = arm.state().moving;
      return "Starting program";
    }
    if (cmd == "stop") {
      abortProgramLocked("dashboard stop");
      arm.stopJ(config.arm.max_acceleration_rad_s2);
      return "Stopped";
    }
    if (cmd == "pause") {
      if (!program_active) return "Failed to execute: pause";
      paused = true;
      arm.stopJ(config.arm.max_acceleration_rad_s2);
      return "Pausing program";
    }
    if (cmd == "unlock protective stop") {
      return arm.unlockProtectiveStop().ok() ? "Protective stop releasing"
                                             : "Cannot unlock protective stop until 5s after occurrence. Always "
                                               "inspect cause of protective stop before unlocking";
    }
    if (cmd == "close popup") return "closing popup";
    if (cmd == "close safety popup") return "closing safety popup";
    if (cmd == "power on") {
      arm.powerOn();
      return "Powering on";
    }
    if (cmd == "power off") {
      abortProgramLocked("power off");
      arm.powerOff();
      return "Powering off";
    }
    if (cmd == "brake release") {
      arm.releaseBrakes();
      return "Brake releasing";
    }
    if (cmd == "isProgramSaved") return "true " + program_name;
    if (cmd == "quit") {
      quit = true;
      return "Disconnected";
    }
    logLocked("error", "dashboard: could not understand '" + cmd + "'");
    return "could not understand: '" + cmd + "'";
  }

  void serveDashboard(int fd) {
    if (!sendText(fd, kDashboardGreeting)) return;
    std::string buffer;
    while (running) {
      const ssize_t n = receiveSome(fd, buffer, kAcceptPollTimeoutMs);
      if (n < 0) break;
      size_t newline;
      bool quit = false;
      while (!quit && (newline = buffer.find('\n')) != std::string::npos) {
        const std::string line = buffer.substr(0, newline);
        buffer.erase(0, newline + 1);
        if (!sendText(fd, dashboardCommand(line, quit) + "\n")) quit = true;
      }
      if (quit || buffer.size() > kMaxScriptBytes) break;
    }
  }

  /// Beyond max_clients_per_port: the dashboard gets a reply line saying so, every port logs it and closes.
  void refuse(FakeUrPort kind, int fd, size_t open) {
    const std::string why = "too many clients on port " + std::to_string(ports[static_cast<int>(kind)]) + " (" +
                            std::to_string(open) + " open, at most " + std::to_string(config.max_clients_per_port) +
                            ")";
    if (kind == FakeUrPort::kDashboard) sendText(fd, "Connection refused: " + why + "\n");
    ::close(fd);
    log("error", "refused a connection: " + why);
  }

  void acceptLoop(FakeUrPort kind) {
    const int listen_fd = listen_fds[static_cast<int>(kind)];
    while (running) {
      pollfd pfd{listen_fd, POLLIN, 0};
      const int ready = ::poll(&pfd, 1, kAcceptPollTimeoutMs);
      reapClients(false);
      if (ready <= 0) continue;
      const int fd = ::accept(listen_fd, nullptr, nullptr);
      if (fd < 0) continue;
      std::lock_guard<std::mutex> lock(clients_mutex);
      if (!running) {
        ::close(fd);
        break;
      }
      const size_t open = clientsOn(kind);
      if (open >= config.max_clients_per_port) {
        refuse(kind, fd, open);
        continue;
      }
      client_fds.insert(fd);
      auto done = std::make_shared<std::atomic<bool>>(false);
      clients.push_back(Client{kind, fd, std::thread(), done});
      clients.back().thread = std::thread(&Impl::serveClient, this, kind, fd, done);
    }
  }
};

Result<std::unique_ptr<FakeUrController>> FakeUrController::start(const FakeUrControllerConfig& config) {
  if (!(config.control_rate_hz > 0.0)) return Error{"fake_ur_controller: control_rate_hz must be positive"};
  if (!(config.time_scale > 0.0 && config.time_scale <= 100.0)) {
    return Error{"fake_ur_controller: time_scale must be in (0, 100]"};
  }
  if (config.max_clients_per_port < 1) return Error{"fake_ur_controller: max_clients_per_port must be >= 1"};
  std::unique_ptr<FakeUrController> controller(new FakeUrController());
  controller->impl_ = std::make_unique<Impl>(config);
  Impl& impl = *controller->impl_;
  const int requested[4] = {config.urscript_port, config.realtime_port, config.rtde_port, config.dashboard_port};
  for (int i = 0; i < 4; ++i) {
    auto fd = listenOn(config.bind_address, requested[i], impl.ports[i]);
    if (!fd) {
      impl.running = false;
      for (int j = 0; j < i; ++j) ::close(impl.listen_fds[j]);
      impl.listen_fds[0] = impl.listen_fds[1] = impl.listen_fds[2] = impl.listen_fds[3] = -1;
      return Error{"fake_ur_controller: " + fd.error()};
    }
    impl.listen_fds[i] = *fd;
  }
  impl.control_thread = std::thread(&Impl::controlLoop, &impl);
  for (int i = 0; i < 4; ++i) impl.listener_threads.emplace_back(&Impl::acceptLoop, &impl, static_cast<FakeUrPort>(i));
  impl.log("info", "listening on " + config.bind_address + " ports " + std::to_string(impl.ports[0]) + " (URScript), " +
                       std::to_string(impl.ports[1]) + " (real-time), " + std::to_string(impl.ports[2]) + " (RTDE), " +
                       std::to_string(impl.ports[3]) + " (dashboard)");
  return controller;
}

FakeUrController::~FakeUrController() { stop(); }

void FakeUrController::stop() {
  if (!impl_) return;
  Impl& impl = *impl_;
  impl.running = false;
  if (impl.control_thread.joinable()) impl.control_thread.join();
  for (auto& t : impl.listener_threads) {
    if (t.joinable()) t.join();
  }
  impl.listener_threads.clear();
  for (int& fd : impl.listen_fds) {
    if (fd >= 0) ::close(fd);
    fd = -1;
  }
  {
    std::lock_guard<std::mutex> lock(impl.clients_mutex);
    for (int fd : impl.client_fds) ::shutdown(fd, SHUT_RDWR);
  }
  impl.reapClients(true);
}

int FakeUrController::port(FakeUrPort which) const { return impl_->ports[static_cast<int>(which)]; }

FakeUrArmState FakeUrController::state() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->arm.state();
}

FakeUrArmState FakeUrController::reportedState() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->reported;
}

bool FakeUrController::programRunning() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->program_active && !impl_->paused;
}

Status FakeUrController::submitScript(const std::string& program) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->submitLocked(program);
}

void FakeUrController::injectProtectiveStop() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->arm.protectiveStop();
  impl_->abortProgramLocked("protective stop (injected)");
  impl_->logLocked("info", "protective stop injected");
}

void FakeUrController::pauseStateStreams(bool paused) { impl_->streams_paused = paused; }

void FakeUrController::dropConnections() {
  std::lock_guard<std::mutex> lock(impl_->clients_mutex);
  for (int fd : impl_->client_fds) ::shutdown(fd, SHUT_RDWR);
}

Status FakeUrController::setJointPositions(const JointVector& q) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->abortProgramLocked("joint positions set");
  Status status = impl_->arm.setJointPositions(q);
  impl_->updateReportedLocked();
  return status;
}

size_t FakeUrController::clientCount() const {
  std::lock_guard<std::mutex> lock(impl_->clients_mutex);
  return impl_->client_fds.size();
}

size_t FakeUrController::clientThreadCount() const {
  std::lock_guard<std::mutex> lock(impl_->clients_mutex);
  return impl_->clients.size();
}

std::vector<std::string> FakeUrController::recentLog() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return {impl_->log_lines.begin(), impl_->log_lines.end()};
}

}  // namespace leaf_probe
