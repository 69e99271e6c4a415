// A fake UR controller on 127.0.0.1 that speaks the real controller's formats, so the real driver (and any RTDE
// client library) can run against it: URScript on 30002 (and 30003), real-time state packets at 125 Hz on 30003,
// RTDE on 30004, dashboard commands on 29999. It moves a simulated UR10 (FakeUrArm) in real time. Test hooks inject
// a protective stop or drop every connection. All public functions are thread-safe.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/fake_ur/fake_ur_arm.h"
#include "leaf_probe/robot/ur_kinematics.h"

namespace YAML {
class Node;
}

namespace leaf_probe {

enum class FakeUrPort { kUrScript, kRealtime, kRtde, kDashboard };

struct FakeUrControllerConfig {
  std::string bind_address = "127.0.0.1";
  // 0 = an ephemeral port (tests); read the bound one with FakeUrController::port().
  int urscript_port = 30002;
  int realtime_port = 30003;
  int rtde_port = 30004;
  int dashboard_port = 29999;
  double control_rate_hz = 125.0;  // CB3: simulation step and real-time packet rate
  // Simulated time advances time_scale x wall time: each tick steps 1/control_rate_hz s of simulated time every
  // 1/(control_rate_hz * time_scale) s of wall time.
  double time_scale = 1.0;
  // Connections open at once on one port; one more is refused (closed at once, logged; the dashboard is told why).
  size_t max_clients_per_port = 8;
  // movel targets given as joint positions move joint-linearly; a (m/s^2) and v (m/s) map to rad/s^2 and rad/s
  // at this reach (the arm's tool travels ~1 m per radian of the leading joint).
  double movel_reach_m = 1.0;
  FakeUrArmConfig arm;
  /// The joint encoders (the simulated world's, config/sim.yaml `world`): the controller reports joint positions
  /// (real-time q_actual, RTDE actual_q, actual_TCP_pose) = true + offset + N(0, noise), fresh noise every tick, and
  /// servos the reported joints to the command, so the arm really stands at command - offset (joint targets of
  /// movej/movel/servoj are commands in the reported frame; the target joints are reported as commanded). Zero: exact.
  JointVector encoder_offset_rad = JointVector::Zero();
  double encoder_noise_rad = 0.0;
  unsigned encoder_seed = 7;
  /// T_base_flange for actual_TCP_pose (times the set_tcp offset); unset: the pose is reported as zeros.
  std::function<Isometry(const JointVector&)> forward_kinematics;
  /// IK for movel/movep with a pose target (nearest solution to the seed); unset: such commands are errors.
  std::function<std::optional<JointVector>(const Isometry&, const JointVector&)> inverse_kinematics;
  /// Called by the control thread after every tick (no lock held) with the new TRUE state; e.g. to publish a clock.
  std::function<void(const FakeUrArmState&)> on_tick;
  /// Lockstep simulated time: asked (under the controller's lock: it must only read, never block) before every tick
  /// whether simulated time may advance to `next_time_s`. When it may not, the tick is held: the arm does not move,
  /// on_tick is not called (the clock stands), and the state streams repeat the held state at their pace, so that
  /// clients keep their connections, as a paused simulator's do. Unset: time runs at time_scale.
  std::function<bool(double next_time_s)> may_advance;
  /// Receives every log line ("[error] ..." / "[info] ..."); unset: stderr.
  std::function<void(const std::string&)> log;
};

/// Sets the four ports from a base: URScript = base, real-time = base + 1, RTDE = base + 2, dashboard = base - 3
/// (30002 gives the real controller's 30002/30003/30004/29999).
void setPortBase(FakeUrControllerConfig& config, int base);

/// Fills forward_kinematics and inverse_kinematics from the UR DH model (default: UR10), so actual_TCP_pose is the
/// flange pose (tool0, no TCP offset) and movel/movep accept poses.
void useUrKinematics(FakeUrControllerConfig& config, const DhParameters& dh = DhParameters::ur10());

Result<FakeUrControllerConfig> loadFakeUrControllerConfig(const YAML::Node& node, const std::string& file);

class FakeUrController {
 public:
  /// Binds all four ports and starts serving. Fails with the port and the reason if one cannot be bound.
  static Result<std::unique_ptr<FakeUrController>> start(const FakeUrControllerConfig& config);
  ~FakeUrController();
  FakeUrController(const FakeUrController&) = delete;
  FakeUrController& operator=(const FakeUrController&) = delete;

  /// Stops every thread and closes every socket (also done by the destructor).
  void stop();

  int port(FakeUrPort which) const;
  /// The TRUE state of the simulated arm (simulation truth: the sim sensors and the auditor use it).
  FakeUrArmState state() const;
  /// The state as the controller reports it to clients (encoder offset and noise of the last tick).
  FakeUrArmState reportedState() const;
  bool programRunning() const;
  /// Runs a URScript program as if received on port 30002 (same parser, same errors).
  Status submitScript(const std::string& program);

  // Test hooks.
  void injectProtectiveStop();
  /// Stops (true) or resumes sending state packets on 30003 and RTDE; connections stay open (a stale stream).
  void pauseStateStreams(bool paused);
  /// Closes every client connection; the servers keep listening for new ones.
  void dropConnections();
  /// Teleports the TRUE joints (the reported ones follow with the encoder offset).
  Status setJointPositions(const JointVector& q);
  size_t clientCount() const;
  /// Client threads not yet joined (finished ones are joined within ~50 ms); for leak tests.
  size_t clientThreadCount() const;
  /// The last log lines (at most 100), oldest first.
  std::vector<std::string> recentLog() const;

 private:
  FakeUrController() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace leaf_probe
