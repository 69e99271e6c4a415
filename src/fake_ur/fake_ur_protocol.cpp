#include "leaf_probe/fake_ur/fake_ur_protocol.h"

#include <cstring>
#include <map>

namespace leaf_probe {

void putU8(std::vector<uint8_t>& out, uint8_t v) { out.push_back(v); }
void putU16(std::vector<uint8_t>& out, uint16_t v) {
  out.push_back(static_cast<uint8_t>(v >> 8));
  out.push_back(static_cast<uint8_t>(v));
}
void putU32(std::vector<uint8_t>& out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<uint8_t>(v >> s));
}
void putU64(std::vector<uint8_t>& out, uint64_t v) {
  for (int s = 56; s >= 0; s -= 8) out.push_back(static_cast<uint8_t>(v >> s));
}
void putDouble(std::vector<uint8_t>& out, double v) {
  uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof(bits));
  putU64(out, bits);
}

double readBigEndianDouble(const uint8_t* data) {
  uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits = (bits << 8) | data[i];
  double v = 0.0;
  std::memcpy(&v, &bits, sizeof(v));
  return v;
}

namespace {

void writeDoubleAt(std::vector<uint8_t>& packet, size_t offset, double v) {
  std::vector<uint8_t> bytes;
  putDouble(bytes, v);
  std::memcpy(packet.data() + offset, bytes.data(), bytes.size());
}

template <typename Vec>
void writeVectorAt(std::vector<uint8_t>& packet, size_t offset, const Vec& v) {
  for (int i = 0; i < v.size(); ++i) writeDoubleAt(packet, offset + 8 * i, v[i]);
}

// Nominal electrical values so that clients see plausible numbers.
constexpr double kMainVoltageV = 48.0;
constexpr double kRobotVoltageV = 48.0;
constexpr double kMotorTemperatureC = 35.0;

}  // namespace

std::vector<uint8_t> encodeRealtimePacket(const FakeUrArmState& s, const UrStateExtras& e) {
  using namespace ur_realtime;
  std::vector<uint8_t> packet(kPacketSize, 0);
  const uint32_t size = static_cast<uint32_t>(kPacketSize);
  for (int i = 0; i < 4; ++i) packet[kMessageSizeOffset + i] = static_cast<uint8_t>(size >> (24 - 8 * i));
  writeDoubleAt(packet, kTimeOffset, s.time_s);
  writeVectorAt(packet, kQTargetOffset, s.q_target);
  writeVectorAt(packet, kQdTargetOffset, s.qd_target);
  writeVectorAt(packet, kQddTargetOffset, s.qdd_target);
  writeVectorAt(packet, kQActualOffset, s.q_actual);
  writeVectorAt(packet, kQdActualOffset, s.qd_actual);
  writeVectorAt(packet, kToolVectorActualOffset, e.tcp_pose);
  writeVectorAt(packet, kTcpSpeedActualOffset, e.tcp_speed);
  writeVectorAt(packet, kToolVectorTargetOffset, e.tcp_pose);
  writeVectorAt(packet, kTcpSpeedTargetOffset, e.tcp_speed);
  writeVectorAt(packet, kMotorTemperaturesOffset, JointVector::Constant(kMotorTemperatureC));
  writeDoubleAt(packet, kRobotModeOffset, static_cast<double>(static_cast<int>(s.robot_mode)));
  writeVectorAt(packet, kJointModesOffset, JointVector::Constant(kJointRunningMode));
  writeDoubleAt(packet, kSafetyModeOffset, static_cast<double>(static_cast<int>(s.safety_mode)));
  writeDoubleAt(packet, kSpeedScalingOffset, e.speed_scaling);
  writeDoubleAt(packet, kVMainOffset, kMainVoltageV);
  writeDoubleAt(packet, kVRobotOffset, kRobotVoltageV);
  writeVectorAt(packet, kVActualOffset, JointVector::Constant(kRobotVoltageV));
  writeDoubleAt(packet, kProgramStateOffset, e.program_running ? kProgramPlaying : kProgramStopped);
  return packet;
}

const char* toString(RtdeType type) {
  switch (type) {
    case RtdeType::kDouble:
      return "DOUBLE";
    case RtdeType::kUint64:
      return "UINT64";
    case RtdeType::kUint32:
      return "UINT32";
    case RtdeType::kInt32:
      return "INT32";
    case RtdeType::kUint8:
      return "UINT8";
    case RtdeType::kBool:
      return "BOOL";
    case RtdeType::kVector3d:
      return "VECTOR3D";
    case RtdeType::kVector6d:
      return "VECTOR6D";
    case RtdeType::kVector6Int32:
      return "VECTOR6INT32";
  }
  return "NOT_FOUND";
}

namespace {

bool registerIndex(const std::string& name, const std::string& prefix, int lo, int hi) {
  if (name.rfind(prefix, 0) != 0) return false;
  const std::string digits = name.substr(prefix.size());
  if (digits.empty() || digits.size() > 3 || digits.find_first_not_of("0123456789") != std::string::npos) return false;
  const int n = std::stoi(digits);
  return n >= lo && n <= hi;
}

}  // namespace

std::optional<RtdeType> rtdeOutputType(const std::string& name) {
  static const std::map<std::string, RtdeType> kOutputs = {
      {"timestamp", RtdeType::kDouble},
      {"target_q", RtdeType::kVector6d},
      {"target_qd", RtdeType::kVector6d},
      {"target_qdd", RtdeType::kVector6d},
      {"target_current", RtdeType::kVector6d},
      {"target_moment", RtdeType::kVector6d},
      {"actual_q", RtdeType::kVector6d},
      {"actual_qd", RtdeType::kVector6d},
      {"actual_current", RtdeType::kVector6d},
      {"joint_control_output", RtdeType::kVector6d},
      {"actual_TCP_pose", RtdeType::kVector6d},
      {"actual_TCP_speed", RtdeType::kVector6d},
      {"actual_TCP_force", RtdeType::kVector6d},
      {"target_TCP_pose", RtdeType::kVector6d},
      {"target_TCP_speed", RtdeType::kVector6d},
      {"actual_digital_input_bits", RtdeType::kUint64},
      {"joint_temperatures", RtdeType::kVector6d},
      {"actual_execution_time", RtdeType::kDouble},
      {"robot_mode", RtdeType::kInt32},
      {"joint_mode", RtdeType::kVector6Int32},
      {"safety_mode", RtdeType::kInt32},
      {"safety_status", RtdeType::kInt32},
      {"actual_tool_accelerometer", RtdeType::kVector3d},
      {"speed_scaling", RtdeType::kDouble},
      {"target_speed_fraction", RtdeType::kDouble},
      {"actual_momentum", RtdeType::kDouble},
      {"actual_main_voltage", RtdeType::kDouble},
      {"actual_robot_voltage", RtdeType::kDouble},
      {"actual_robot_current", RtdeType::kDouble},
      {"actual_joint_voltage", RtdeType::kVector6d},
      {"actual_digital_output_bits", RtdeType::kUint64},
      {"runtime_state", RtdeType::kUint32},
      {"elbow_position", RtdeType::kVector3d},
      {"elbow_velocity", RtdeType::kVector3d},
      {"robot_status_bits", RtdeType::kUint32},
      {"safety_status_bits", RtdeType::kUint32},
      {"analog_io_types", RtdeType::kUint32},
      {"standard_analog_input0", RtdeType::kDouble},
      {"standard_analog_input1", RtdeType::kDouble},
      {"standard_analog_output0", RtdeType::kDouble},
      {"standard_analog_output1", RtdeType::kDouble},
      {"io_current", RtdeType::kDouble},
      {"tool_mode", RtdeType::kUint32},
      {"tool_output_voltage", RtdeType::kInt32},
      {"tool_output_current", RtdeType::kDouble},
      {"tool_temperature", RtdeType::kDouble},
      {"output_bit_registers0_to_31", RtdeType::kUint32},
      {"output_bit_registers32_to_63", RtdeType::kUint32},
  };
  auto it = kOutputs.find(name);
  if (it != kOutputs.end()) return it->second;
  if (registerIndex(name, "output_int_register_", 0, 47)) return RtdeType::kInt32;
  if (registerIndex(name, "output_double_register_", 0, 47)) return RtdeType::kDouble;
  if (registerIndex(name, "output_bit_register_", 64, 127)) return RtdeType::kBool;
  return std::nullopt;
}

std::optional<RtdeType> rtdeInputType(const std::string& name) {
  static const std::map<std::string, RtdeType> kInputs = {
      {"speed_slider_mask", RtdeType::kUint32},
      {"speed_slider_fraction", RtdeType::kDouble},
      {"standard_digital_output_mask", RtdeType::kUint8},
      {"standard_digital_output", RtdeType::kUint8},
      {"configurable_digital_output_mask", RtdeType::kUint8},
      {"configurable_digital_output", RtdeType::kUint8},
      {"tool_digital_output_mask", RtdeType::kUint8},
      {"tool_digital_output", RtdeType::kUint8},
  };
  auto it = kInputs.find(name);
  if (it != kInputs.end()) return it->second;
  if (registerIndex(name, "input_int_register_", 0, 47)) return RtdeType::kInt32;
  if (registerIndex(name, "input_double_register_", 0, 47)) return RtdeType::kDouble;
  if (registerIndex(name, "input_bit_register_", 64, 127)) return RtdeType::kBool;
  return std::nullopt;
}

void appendRtdeValue(const std::string& name, RtdeType type, const FakeUrArmState& s, const UrStateExtras& e,
                     std::vector<uint8_t>& out) {
  auto vec6 = [&out](const Eigen::Matrix<double, 6, 1>& v) {
    for (int i = 0; i < 6; ++i) putDouble(out, v[i]);
  };
  const Eigen::Matrix<double, 6, 1> zero = Eigen::Matrix<double, 6, 1>::Zero();
  switch (type) {
    case RtdeType::kVector6d:
      if (name == "target_q") return vec6(s.q_target);
      if (name == "target_qd") return vec6(s.qd_target);
      if (name == "target_qdd") return vec6(s.qdd_target);
      if (name == "actual_q") return vec6(s.q_actual);
      if (name == "actual_qd") return vec6(s.qd_actual);
      if (name == "actual_TCP_pose" || name == "target_TCP_pose") return vec6(e.tcp_pose);
      if (name == "actual_TCP_speed" || name == "target_TCP_speed") return vec6(e.tcp_speed);
      if (name == "joint_temperatures") return vec6(JointVector::Constant(kMotorTemperatureC));
      if (name == "actual_joint_voltage") return vec6(JointVector::Constant(kRobotVoltageV));
      return vec6(zero);
    case RtdeType::kVector6Int32:
      for (int i = 0; i < 6; ++i) putU32(out, static_cast<uint32_t>(static_cast<int>(ur_realtime::kJointRunningMode)));
      return;
    case RtdeType::kVector3d:
      for (int i = 0; i < 3; ++i) putDouble(out, 0.0);
      return;
    case RtdeType::kDouble:
      if (name == "timestamp") return putDouble(out, s.time_s);
      if (name == "speed_scaling" || name == "target_speed_fraction") return putDouble(out, e.speed_scaling);
      if (name == "actual_main_voltage") return putDouble(out, kMainVoltageV);
      if (name == "actual_robot_voltage") return putDouble(out, kRobotVoltageV);
      return putDouble(out, 0.0);
    case RtdeType::kInt32:
      if (name == "robot_mode") return putU32(out, static_cast<uint32_t>(static_cast<int>(s.robot_mode)));
      if (name == "safety_mode" || name == "safety_status") {
        return putU32(out, static_cast<uint32_t>(static_cast<int>(s.safety_mode)));
      }
      return putU32(out, 0);
    case RtdeType::kUint32:
      // runtime_state: 1 = stopped, 2 = playing (RTDE guide).
      if (name == "runtime_state") return putU32(out, e.program_running ? 2u : 1u);
      if (name == "robot_status_bits") {
        const bool on = s.robot_mode == UrRobotMode::kRunning || s.robot_mode == UrRobotMode::kIdle;
        return putU32(out, (on ? 1u : 0u) | (e.program_running ? 2u : 0u));
      }
      if (name == "safety_status_bits") {
        const bool normal = s.safety_mode == UrSafetyMode::kNormal;
        const bool pstop = s.safety_mode == UrSafetyMode::kProtectiveStop;
        return putU32(out, (normal ? 1u : 0u) | (pstop ? 4u : 0u));
      }
      return putU32(out, 0);
    case RtdeType::kUint64:
      return putU64(out, 0);
    case RtdeType::kUint8:
    case RtdeType::kBool:
      return putU8(out, 0);
  }
}

std::vector<uint8_t> rtdePackage(uint8_t type, const std::vector<uint8_t>& payload) {
  std::vector<uint8_t> out;
  putU16(out, static_cast<uint16_t>(rtde::kHeaderSize + payload.size()));
  putU8(out, type);
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

}  // namespace leaf_probe
