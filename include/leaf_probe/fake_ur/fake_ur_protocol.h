// Wire formats of the UR controller that the fake controller speaks: the real-time interface state packet
// (port 30003, CB3 software 3.5+ layout, 1108 bytes, big-endian doubles after a 4-byte big-endian length) and
// RTDE (port 30004, protocol versions 1 and 2). Encoding only; sockets live in fake_ur_controller.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/types.h"
#include "leaf_probe/fake_ur/fake_ur_arm.h"

namespace leaf_probe {

/// Byte offsets in the real-time packet (Universal Robots "Realtime Client Interface", CB3 3.5+).
namespace ur_realtime {
constexpr size_t kMessageSizeOffset = 0;
constexpr size_t kTimeOffset = 4;
constexpr size_t kQTargetOffset = 12;
constexpr size_t kQdTargetOffset = 60;
constexpr size_t kQddTargetOffset = 108;
constexpr size_t kITargetOffset = 156;
constexpr size_t kMTargetOffset = 204;
constexpr size_t kQActualOffset = 252;
constexpr size_t kQdActualOffset = 300;
constexpr size_t kIActualOffset = 348;
constexpr size_t kIControlOffset = 396;
constexpr size_t kToolVectorActualOffset = 444;
constexpr size_t kTcpSpeedActualOffset = 492;
constexpr size_t kTcpForceOffset = 540;
constexpr size_t kToolVectorTargetOffset = 588;
constexpr size_t kTcpSpeedTargetOffset = 636;
constexpr size_t kDigitalInputBitsOffset = 684;
constexpr size_t kMotorTemperaturesOffset = 692;
constexpr size_t kControllerTimerOffset = 740;
constexpr size_t kTestValueOffset = 748;
constexpr size_t kRobotModeOffset = 756;
constexpr size_t kJointModesOffset = 764;
constexpr size_t kSafetyModeOffset = 812;
constexpr size_t kToolAccelerometerOffset = 868;
constexpr size_t kSpeedScalingOffset = 940;
constexpr size_t kLinearMomentumNormOffset = 948;
constexpr size_t kVMainOffset = 972;
constexpr size_t kVRobotOffset = 980;
constexpr size_t kIRobotOffset = 988;
constexpr size_t kVActualOffset = 996;
constexpr size_t kDigitalOutputsOffset = 1044;
constexpr size_t kProgramStateOffset = 1052;
constexpr size_t kElbowPositionOffset = 1060;
constexpr size_t kElbowVelocityOffset = 1084;
constexpr size_t kPacketSize = 1108;
constexpr double kJointRunningMode = 253.0;
constexpr double kProgramStopped = 1.0;
constexpr double kProgramPlaying = 2.0;
}  // namespace ur_realtime

/// Everything a state packet carries beyond the arm itself.
struct UrStateExtras {
  Eigen::Matrix<double, 6, 1> tcp_pose = Eigen::Matrix<double, 6, 1>::Zero();  // x y z rx ry rz (rotation vector)
  Eigen::Matrix<double, 6, 1> tcp_speed = Eigen::Matrix<double, 6, 1>::Zero();
  bool program_running = false;
  double speed_scaling = 1.0;
};

std::vector<uint8_t> encodeRealtimePacket(const FakeUrArmState& state, const UrStateExtras& extras);
/// Reads a big-endian double at `offset` (tests and clients).
double readBigEndianDouble(const uint8_t* data);

namespace rtde {
constexpr uint8_t kRequestProtocolVersion = 86;      // 'V'
constexpr uint8_t kGetUrControlVersion = 118;        // 'v'
constexpr uint8_t kTextMessage = 77;                 // 'M'
constexpr uint8_t kDataPackage = 85;                 // 'U'
constexpr uint8_t kControlPackageSetupOutputs = 79;  // 'O'
constexpr uint8_t kControlPackageSetupInputs = 73;   // 'I'
constexpr uint8_t kControlPackageStart = 83;         // 'S'
constexpr uint8_t kControlPackagePause = 80;         // 'P'
constexpr size_t kHeaderSize = 3;                    // uint16 size (incl. header) + uint8 type
constexpr double kMaxFrequencyHz = 125.0;            // CB3
}  // namespace rtde

/// Output variable types as RTDE names them.
enum class RtdeType { kDouble, kUint64, kUint32, kInt32, kUint8, kBool, kVector3d, kVector6d, kVector6Int32 };
const char* toString(RtdeType type);

/// The RTDE type of a standard output variable name (timestamp, actual_q, actual_TCP_pose, robot_mode, ...), or
/// nullopt for an unknown name (answered NOT_FOUND).
std::optional<RtdeType> rtdeOutputType(const std::string& name);
/// The RTDE type of a standard input variable name (input_int_register_N, speed_slider_fraction, ...).
std::optional<RtdeType> rtdeInputType(const std::string& name);

/// Appends the big-endian encoding of variable `name` from the state.
void appendRtdeValue(const std::string& name, RtdeType type, const FakeUrArmState& state, const UrStateExtras& extras,
                     std::vector<uint8_t>& out);

/// Big-endian writers.
void putU8(std::vector<uint8_t>& out, uint8_t v);
void putU16(std::vector<uint8_t>& out, uint16_t v);
void putU32(std::vector<uint8_t>& out, uint32_t v);
void putU64(std::vector<uint8_t>& out, uint64_t v);
void putDouble(std::vector<uint8_t>& out, double v);
/// A complete RTDE package: header (size, type) + payload.
std::vector<uint8_t> rtdePackage(uint8_t type, const std::vector<uint8_t>& payload);

}  // namespace leaf_probe
