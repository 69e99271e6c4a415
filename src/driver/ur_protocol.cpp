#include "leaf_probe/driver/ur_protocol.h"

#include <cmath>
#include <cstring>
#include <sstream>

namespace leaf_probe {
namespace ur {
namespace {

constexpr double kMaxPlausibleJointRad = 100.0;  // beyond any joint range: the packet is garbage
constexpr double kMaxPlausibleJointSpeedRad = 100.0;

uint32_t readU32(const uint8_t* p) {
  return (static_cast<uint32_t>(p[0]) << 24) | (static_cast<uint32_t>(p[1]) << 16) |
         (static_cast<uint32_t>(p[2]) << 8) | static_cast<uint32_t>(p[3]);
}

uint64_t readU64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return v;
}

double readDouble(const uint8_t* p) {
  const uint64_t bits = readU64(p);
  double v;
  std::memcpy(&v, &bits, sizeof(v));
  return v;
}

int32_t readI32(const uint8_t* p) {
  const uint32_t u = readU32(p);
  int32_t v;
  std::memcpy(&v, &u, sizeof(v));
  return v;
}

JointVector readJoints(const uint8_t* p) {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i) q[i] = readDouble(p + 8 * i);
  return q;
}

void appendU16(std::vector<uint8_t>& out, uint16_t v) {
  out.push_back(static_cast<uint8_t>(v >> 8));
  out.push_back(static_cast<uint8_t>(v & 0xff));
}

void appendDouble(std::vector<uint8_t>& out, double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, sizeof(bits));
  for (int i = 7; i >= 0; --i) out.push_back(static_cast<uint8_t>((bits >> (8 * i)) & 0xff));
}

bool plausibleJoints(const JointVector& q, double bound) { return q.allFinite() && q.cwiseAbs().maxCoeff() <= bound; }

bool integral(double x) { return std::isfinite(x) && x == std::floor(x) && std::abs(x) < 1e6; }

/// 1.x real-time robot modes: 0 running, 1 freedrive, 2 ready, 3 initialising, 4 security stopped, 5 emergency
/// stopped, 6 fatal error, 7 no power, 8 not connected, 9 shutdown, 10 safeguard stop.
void legacyModes(double code, RobotMode& robot, SafetyMode& safety) {
  safety = SafetyMode::kNormal;
  switch (integral(code) ? static_cast<int>(code) : -1) {
    case 0:
      robot = RobotMode::kRunning;
      return;
    case 1:
      robot = RobotMode::kBackdrive;
      return;
    case 2:
      robot = RobotMode::kIdle;
      return;
    case 3:
      robot = RobotMode::kBooting;
      return;
    case 4:
      robot = RobotMode::kRunning;
      safety = SafetyMode::kProtectiveStop;
      return;
    case 5:
      robot = RobotMode::kRunning;
      safety = SafetyMode::kRobotEmergencyStop;
      return;
    case 6:
      robot = RobotMode::kRunning;
      safety = SafetyMode::kFault;
      return;
    case 7:
    case 9:
      robot = RobotMode::kPowerOff;
      return;
    case 8:
      robot = RobotMode::kDisconnected;
      return;
    case 10:
      robot = RobotMode::kRunning;
      safety = SafetyMode::kSafeguardStop;
      return;
    default:
      robot = RobotMode::kUnknown;
      safety = SafetyMode::kUnknown;
  }
}

}  // namespace

RobotMode robotModeFromCode(double code) {
  if (!integral(code) || code < -1 || code > 8) return RobotMode::kUnknown;
  return static_cast<RobotMode>(static_cast<int>(code));
}

SafetyMode safetyModeFromCode(double code) {
  if (!integral(code) || code < 1 || code > 13) return SafetyMode::kUnknown;
  return static_cast<SafetyMode>(static_cast<int>(code));
}

bool isEmergencyStop(SafetyMode mode) {
  return mode == SafetyMode::kSystemEmergencyStop || mode == SafetyMode::kRobotEmergencyStop;
}

// ---------------------------------------------------------------------------------------------------------------
namespace realtime {

const std::vector<Layout>& layouts() {
  static const std::vector<Layout> kLayouts = [] {
    constexpr size_t n = Layout::npos;
    std::vector<Layout> v;
    // bytes, versions, time, q_target, q_actual, qd_actual, robot_mode, safety_mode, speed_scaling,
    // program_state, legacy modes. Software 1.x: after qd/I actual come the accelerometer, unused values, TCP
    // force, tool vector, TCP speed, digital inputs, motor temperatures, controller timer, test value, then robot
    // mode (1.5+) and joint modes (1.8). Software 3.x/5.x: I control, tool vector and speed (actual and target),
    // ..., robot mode 756, joint modes 764, safety mode 812, ..., speed scaling 940, ..., digital outputs 1044,
    // program state 1052 (3.2+), elbow position/velocity 1060/1084 (3.5+), safety status 1108 (3.10+), ...
    v.push_back({756, "1.x before 1.5", 4, 12, 252, 300, n, n, n, n, true});
    v.push_back({764, "1.5-1.7", 4, 12, 252, 300, 756, n, n, n, true});
    v.push_back({812, "1.8", 4, 12, 252, 300, 756, n, n, n, true});
    v.push_back({1044, "3.0-3.1", 4, 12, 252, 300, 756, 812, 940, n, false});
    v.push_back({1060, "3.2-3.4", 4, 12, 252, 300, 756, 812, 940, 1052, false});
    v.push_back({1108, "3.5-3.9", 4, 12, 252, 300, 756, 812, 940, 1052, false});
    v.push_back({1116, "3.10-3.13 / 5.0-5.3", 4, 12, 252, 300, 756, 812, 940, 1052, false});
    v.push_back({1140, "3.14+ / 5.4-5.8", 4, 12, 252, 300, 756, 812, 940, 1052, false});
    v.push_back({1220, "5.9+", 4, 12, 252, 300, 756, 812, 940, 1052, false});
    return v;
  }();
  return kLayouts;
}

const Layout* layoutForLength(size_t bytes) {
  for (const auto& layout : layouts()) {
    if (layout.bytes == bytes) return &layout;
  }
  const Layout& newest = layouts().back();
  if (bytes > newest.bytes && bytes <= kMaxPacketBytes && (bytes - kLengthHeaderBytes) % 8 == 0) return &newest;
  return nullptr;
}

Result<RobotState> decodePacket(const uint8_t* data, size_t size) {
  if (size < kLengthHeaderBytes) return Error{"real-time packet shorter than its length header"};
  const size_t length = readU32(data);
  if (length != size) {
    return Error{"real-time packet of " + std::to_string(size) + " bytes says it has " + std::to_string(length)};
  }
  const Layout* layout = layoutForLength(length);
  if (!layout) return Error{"real-time packet length " + std::to_string(length) + " matches no controller version"};
  RobotState s;
  s.packet_size = length;
  s.layout = std::string("realtime ") + layout->versions + " (" + std::to_string(length) + " bytes)";
  s.controller_time_s = readDouble(data + layout->time);
  s.q_actual = readJoints(data + layout->q_actual);
  s.qd_actual = readJoints(data + layout->qd_actual);
  s.q_target = readJoints(data + layout->q_target);
  if (!std::isfinite(s.controller_time_s) || s.controller_time_s < 0.0) {
    return Error{"real-time packet: controller time is not a finite non-negative number"};
  }
  if (!plausibleJoints(s.q_actual, kMaxPlausibleJointRad) || !plausibleJoints(s.q_target, kMaxPlausibleJointRad) ||
      !plausibleJoints(s.qd_actual, kMaxPlausibleJointSpeedRad)) {
    return Error{"real-time packet: joint values are not finite or out of any joint range"};
  }
  if (layout->robot_mode != Layout::npos) {
    const double code = readDouble(data + layout->robot_mode);
    if (layout->legacy_robot_modes) {
      legacyModes(code, s.robot_mode, s.safety_mode);
    } else {
      s.robot_mode = robotModeFromCode(code);
    }
  }
  if (layout->safety_mode != Layout::npos) s.safety_mode = safetyModeFromCode(readDouble(data + layout->safety_mode));
  if (layout->speed_scaling != Layout::npos) {
    const double scaling = readDouble(data + layout->speed_scaling);
    s.speed_scaling = std::isfinite(scaling) ? scaling : 0.0;
  }
  if (layout->program_state != Layout::npos) {
    s.program_running = readDouble(data + layout->program_state) == 2.0;  // 1 stopped, 2 playing
  }
  return s;
}

Status StreamFramer::feed(const uint8_t* data, size_t size, std::vector<std::vector<uint8_t>>& packets) {
  buffer_.insert(buffer_.end(), data, data + size);
  size_t at = 0;
  Status status = Status::Ok();
  while (buffer_.size() - at >= kLengthHeaderBytes) {
    const size_t length = readU32(buffer_.data() + at);
    if (!layoutForLength(length)) {
      status = Error{"real-time stream: packet length " + std::to_string(length) +
                     " matches no controller version (garbage or a desynchronised stream)"};
      buffer_.clear();
      return status;
    }
    if (buffer_.size() - at < length) break;
    packets.emplace_back(buffer_.begin() + static_cast<std::ptrdiff_t>(at),
                         buffer_.begin() + static_cast<std::ptrdiff_t>(at + length));
    at += length;
  }
  buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(at));
  return status;
}

}  // namespace realtime

// ---------------------------------------------------------------------------------------------------------------
namespace rtde {

const std::vector<std::string>& outputVariables() {
  static const std::vector<std::string> kNames = {"timestamp",  "actual_q",    "actual_qd",     "target_q",
                                                  "robot_mode", "safety_mode", "runtime_state", "speed_scaling"};
  return kNames;
}

namespace {
const std::vector<std::string>& expectedTypes() {
  static const std::vector<std::string> kTypes = {"DOUBLE", "VECTOR6D", "VECTOR6D", "VECTOR6D",
                                                  "INT32",  "INT32",    "UINT32",   "DOUBLE"};
  return kTypes;
}
size_t typeBytes(const std::string& type) {
  if (type == "DOUBLE" || type == "UINT64") return 8;
  if (type == "VECTOR6D") return 48;
  if (type == "VECTOR3D") return 24;
  if (type == "VECTOR6INT32") return 24;
  if (type == "INT32" || type == "UINT32") return 4;
  if (type == "UINT8" || type == "BOOL") return 1;
  return 0;
}
std::vector<std::string> splitCommas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}
}  // namespace

std::vector<uint8_t> encodePackage(uint8_t type, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> out;
  appendU16(out, static_cast<uint16_t>(payload.size() + kHeaderBytes));
  out.push_back(type);
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

std::vector<uint8_t> requestProtocolVersion(uint16_t version) {
  std::vector<uint8_t> payload;
  appendU16(payload, version);
  return encodePackage(kRequestProtocolVersion, payload);
}

std::vector<uint8_t> setupOutputs(double frequency_hz, const std::vector<std::string>& names) {
  std::vector<uint8_t> payload;
  appendDouble(payload, frequency_hz);
  std::string joined;
  for (const auto& n : names) joined += (joined.empty() ? "" : ",") + n;
  payload.insert(payload.end(), joined.begin(), joined.end());
  return encodePackage(kSetupOutputs, payload);
}

std::vector<uint8_t> startPackage() { return encodePackage(kStart, {}); }

Status StreamFramer::feed(const uint8_t* data, size_t size, std::vector<Package>& packages) {
  buffer_.insert(buffer_.end(), data, data + size);
  size_t at = 0;
  while (buffer_.size() - at >= kHeaderBytes) {
    const size_t length = (static_cast<size_t>(buffer_[at]) << 8) | buffer_[at + 1];
    if (length < kHeaderBytes) {
      buffer_.clear();
      return Error{"RTDE stream: package size " + std::to_string(length) + " is below the header size"};
    }
    if (buffer_.size() - at < length) break;
    Package p;
    p.type = buffer_[at + 2];
    p.payload.assign(buffer_.begin() + static_cast<std::ptrdiff_t>(at + kHeaderBytes),
                     buffer_.begin() + static_cast<std::ptrdiff_t>(at + length));
    packages.push_back(std::move(p));
    at += length;
  }
  buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(at));
  return Status::Ok();
}

Result<Recipe> parseSetupOutputsReply(const Package& package, const std::vector<std::string>& names) {
  if (package.type != kSetupOutputs) return Error{"RTDE: expected a setup-outputs reply"};
  if (package.payload.empty()) return Error{"RTDE: empty setup-outputs reply"};
  Recipe recipe;
  recipe.id = package.payload[0];
  recipe.types = splitCommas(std::string(package.payload.begin() + 1, package.payload.end()));
  if (recipe.types.size() != names.size()) {
    return Error{"RTDE: setup-outputs reply lists " + std::to_string(recipe.types.size()) + " types for " +
                 std::to_string(names.size()) + " variables"};
  }
  for (size_t i = 0; i < names.size(); ++i) {
    if (recipe.types[i] == "NOT_FOUND") return Error{"RTDE: the controller does not know '" + names[i] + "'"};
    if (names == outputVariables() && recipe.types[i] != expectedTypes()[i]) {
      return Error{"RTDE: '" + names[i] + "' has type " + recipe.types[i] + ", expected " + expectedTypes()[i]};
    }
  }
  if (recipe.id == 0) return Error{"RTDE: the controller refused the output recipe"};
  return recipe;
}

Result<RobotState> decodeDataPackage(const Package& package, const Recipe& recipe) {
  if (package.type != kDataPackage) return Error{"RTDE: not a data package"};
  size_t expected = 1;
  for (const auto& t : recipe.types) expected += typeBytes(t);
  if (package.payload.size() != expected) {
    return Error{"RTDE: data package of " + std::to_string(package.payload.size()) + " bytes, expected " +
                 std::to_string(expected)};
  }
  if (package.payload[0] != recipe.id)
    return Error{"RTDE: data package for recipe " + std::to_string(package.payload[0])};
  const uint8_t* p = package.payload.data() + 1;
  RobotState s;
  s.packet_size = package.payload.size() + kHeaderBytes;
  s.layout = "rtde v2";
  s.controller_time_s = readDouble(p);
  s.q_actual = readJoints(p + 8);
  s.qd_actual = readJoints(p + 56);
  s.q_target = readJoints(p + 104);
  s.robot_mode = robotModeFromCode(readI32(p + 152));
  s.safety_mode = safetyModeFromCode(readI32(p + 156));
  const uint32_t runtime_state = readU32(p + 160);  // 0 stopping, 1 stopped, 2 playing, 3 pausing, 4 paused, 5 resuming
  s.program_running = runtime_state == 2 || runtime_state == 5;
  s.speed_scaling = readDouble(p + 164);
  if (!std::isfinite(s.controller_time_s) || s.controller_time_s < 0.0) {
    return Error{"RTDE: timestamp is not a finite non-negative number"};
  }
  if (!plausibleJoints(s.q_actual, kMaxPlausibleJointRad) || !plausibleJoints(s.q_target, kMaxPlausibleJointRad) ||
      !plausibleJoints(s.qd_actual, kMaxPlausibleJointSpeedRad)) {
    return Error{"RTDE: joint values are not finite or out of any joint range"};
  }
  return s;
}

std::string textMessage(const Package& package) {
  const auto& b = package.payload;
  if (b.empty()) return "";
  const size_t n = std::min<size_t>(b[0], b.size() - 1);
  return std::string(b.begin() + 1, b.begin() + 1 + static_cast<std::ptrdiff_t>(n));
}

}  // namespace rtde
}  // namespace ur
}  // namespace leaf_probe
