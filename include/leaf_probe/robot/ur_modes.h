// The UR controller's robot and safety modes, one definition for the driver (which reads them) and the fake
// controller (which reports them).
#pragma once

#include <string>

namespace leaf_probe {
namespace ur {

/// Robot modes (CB3 / e-Series numbering, real-time interface and RTDE robot_mode; the real-time interface of 1.x
/// software used another set, which the driver maps to these).
enum class RobotMode : int {
  kUnknown = -2,
  kNoController = -1,
  kDisconnected = 0,
  kConfirmSafety = 1,
  kBooting = 2,
  kPowerOff = 3,
  kPowerOn = 4,
  kIdle = 5,
  kBackdrive = 6,
  kRunning = 7,
  kUpdatingFirmware = 8
};
/// Safety modes (real-time interface and RTDE safety_mode).
enum class SafetyMode : int {
  kUnknown = 0,
  kNormal = 1,
  kReduced = 2,
  kProtectiveStop = 3,
  kRecovery = 4,
  kSafeguardStop = 5,
  kSystemEmergencyStop = 6,
  kRobotEmergencyStop = 7,
  kViolation = 8,
  kFault = 9,
  kValidateJointId = 10,
  kUndefined = 11,
  kAutomaticModeSafeguardStop = 12,
  kSystemThreePositionEnablingStop = 13
};
/// The controller's names: "RUNNING", "PROTECTIVE_STOP", ...; "UNKNOWN" for a value outside the list.
std::string robotModeName(RobotMode mode);
std::string safetyModeName(SafetyMode mode);

}  // namespace ur
}  // namespace leaf_probe
