#include "leaf_probe/robot/ur_modes.h"

namespace leaf_probe {
namespace ur {

std::string robotModeName(RobotMode mode) {
  switch (mode) {
    case RobotMode::kUnknown:
      return "UNKNOWN";
    case RobotMode::kNoController:
      return "NO_CONTROLLER";
    case RobotMode::kDisconnected:
      return "DISCONNECTED";
    case RobotMode::kConfirmSafety:
      return "CONFIRM_SAFETY";
    case RobotMode::kBooting:
      return "BOOTING";
    case RobotMode::kPowerOff:
      return "POWER_OFF";
    case RobotMode::kPowerOn:
      return "POWER_ON";
    case RobotMode::kIdle:
      return "IDLE";
    case RobotMode::kBackdrive:
      return "BACKDRIVE";
    case RobotMode::kRunning:
      return "RUNNING";
    case RobotMode::kUpdatingFirmware:
      return "UPDATING_FIRMWARE";
  }
  return "UNKNOWN";
}

std::string safetyModeName(SafetyMode mode) {
  static const char* kNames[] = {"UNKNOWN",
                                 "NORMAL",
                                 "REDUCED",
                                 "PROTECTIVE_STOP",
                                 "RECOVERY",
                                 "SAFEGUARD_STOP",
                                 "SYSTEM_EMERGENCY_STOP",
                                 "ROBOT_EMERGENCY_STOP",
                                 "VIOLATION",
                                 "FAULT",
                                 "VALIDATE_JOINT_ID",
                                 "UNDEFINED_SAFETY_MODE",
                                 "AUTOMATIC_MODE_SAFEGUARD_STOP",
                                 "SYSTEM_THREE_POSITION_ENABLING_STOP"};
  const int i = static_cast<int>(mode);
  return i >= 0 && i < static_cast<int>(sizeof(kNames) / sizeof(kNames[0])) ? kNames[i] : "UNKNOWN";
}

}  // namespace ur
}  // namespace leaf_probe
