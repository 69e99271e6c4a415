// The UR controller's state formats as the driver reads them, written from the Universal Robots "Realtime Client
// Interface" and "RTDE" documentation and independent of the fake controller's encoder: the real-time packet of
// port 30003 (a 4-byte big-endian length, then big-endian doubles; the layout depends on the controller software
// version and is chosen by the length) and RTDE (port 30004, protocol version 2: 3-byte header of uint16 size and
// uint8 type, big-endian payload). Pure functions, no sockets.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/robot/ur_modes.h"

namespace leaf_probe {
namespace ur {

RobotMode robotModeFromCode(double code);
SafetyMode safetyModeFromCode(double code);
bool isEmergencyStop(SafetyMode mode);

/// One state sample from the controller, whichever interface it came from.
struct RobotState {
  double controller_time_s = 0.0;  // time since the controller started
  JointVector q_actual = JointVector::Zero();
  JointVector qd_actual = JointVector::Zero();
  JointVector q_target = JointVector::Zero();
  RobotMode robot_mode = RobotMode::kUnknown;
  SafetyMode safety_mode = SafetyMode::kUnknown;
  std::optional<bool> program_running;  // unknown in real-time layouts before 3.2
  double speed_scaling = 1.0;
  size_t packet_size = 0;  // real-time packet length, or RTDE package size
  std::string layout;      // e.g. "realtime 3.5-3.9 (1108 bytes)" or "rtde v2"
};

// ---------------------------------------------------------------------------------------------------------------
// Real-time interface (30003).
namespace realtime {
constexpr size_t kLengthHeaderBytes = 4;
constexpr size_t kMinPacketBytes = 756;   // the oldest documented layout
constexpr size_t kMaxPacketBytes = 4096;  // no documented layout is near this; anything longer is garbage

/// Byte offsets of the fields the driver reads; npos = not in this layout.
struct Layout {
  static constexpr size_t npos = static_cast<size_t>(-1);
  size_t bytes;
  const char* versions;
  size_t time = 4;
  size_t q_target = 12;
  size_t q_actual = 252;
  size_t qd_actual = 300;
  size_t robot_mode = npos;
  size_t safety_mode = npos;
  size_t speed_scaling = npos;
  size_t program_state = npos;
  bool legacy_robot_modes = false;  // 1.x numbering
};

/// The documented layouts, by packet length.
const std::vector<Layout>& layouts();
/// The layout for a packet of `bytes` (the length header's value): a documented one, or for a longer packet of
/// 4 + 8 n bytes the newest documented layout (later versions append fields); nullptr for an impossible length.
const Layout* layoutForLength(size_t bytes);

/// Decodes one complete packet (including its length header).
Result<RobotState> decodePacket(const uint8_t* data, size_t size);

/// Cuts a TCP byte stream into packets by the length header. A length no layout explains is an error (the stream
/// cannot be resynchronised; the caller reconnects).
class StreamFramer {
 public:
  /// Appends bytes; complete packets are appended to `packets`. Returns an error on an impossible length.
  Status feed(const uint8_t* data, size_t size, std::vector<std::vector<uint8_t>>& packets);
  void reset() { buffer_.clear(); }
  size_t buffered() const { return buffer_.size(); }

 private:
  std::vector<uint8_t> buffer_;
};
}  // namespace realtime

// ---------------------------------------------------------------------------------------------------------------
// RTDE (30004).
namespace rtde {
constexpr uint8_t kRequestProtocolVersion = 'V';
constexpr uint8_t kGetUrControlVersion = 'v';
constexpr uint8_t kTextMessage = 'M';
constexpr uint8_t kDataPackage = 'U';
constexpr uint8_t kSetupOutputs = 'O';
constexpr uint8_t kSetupInputs = 'I';
constexpr uint8_t kStart = 'S';
constexpr uint8_t kPause = 'P';
constexpr size_t kHeaderBytes = 3;
constexpr uint16_t kProtocolVersion = 2;

struct Package {
  uint8_t type = 0;
  std::vector<uint8_t> payload;
};

/// The state variables the driver subscribes to, in recipe order.
const std::vector<std::string>& outputVariables();

std::vector<uint8_t> encodePackage(uint8_t type, const std::vector<uint8_t>& payload);
std::vector<uint8_t> requestProtocolVersion(uint16_t version);
std::vector<uint8_t> setupOutputs(double frequency_hz, const std::vector<std::string>& names);
std::vector<uint8_t> startPackage();

/// Cuts the byte stream into packages; a size below the header is an error.
class StreamFramer {
 public:
  Status feed(const uint8_t* data, size_t size, std::vector<Package>& packages);

 private:
  std::vector<uint8_t> buffer_;
};

/// Reply to kSetupOutputs (v2): recipe id and the variable types; fails when a name is NOT_FOUND or the types are
/// not the ones the driver decodes.
struct Recipe {
  uint8_t id = 0;
  std::vector<std::string> types;
};
Result<Recipe> parseSetupOutputsReply(const Package& package, const std::vector<std::string>& names);
/// Decodes a data package for `recipe` of outputVariables().
Result<RobotState> decodeDataPackage(const Package& package, const Recipe& recipe);
/// The text of a kTextMessage package (v2: length-prefixed message and source, level).
std::string textMessage(const Package& package);
}  // namespace rtde

}  // namespace ur
}  // namespace leaf_probe
