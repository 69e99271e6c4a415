# State of the UR controller as seen by ur_driver (published on robot_status at ~status_rate_hz).
std_msgs/Header header
bool connected                 # the state stream is up
bool state_stale               # connected, but the last state is older than the driver's ~stale_after_s
bool ready                     # a path goal would be accepted now
string not_ready_reason        # why not (empty when ready): not connected (and why), state stale, robot mode, ...
string robot_mode              # RUNNING, POWER_OFF, IDLE, ... (UNKNOWN before any state)
string safety_mode             # NORMAL, PROTECTIVE_STOP, ROBOT_EMERGENCY_STOP, ...
bool program_running
bool program_state_known       # false for real-time layouts before software 3.2
float64 state_age_s            # age of the last state, wall seconds (-1: none yet)
string state_interface         # realtime | rtde
string packet_layout           # e.g. "realtime 3.5-3.9 (1108 bytes)"
uint64 rejected_packets        # undecodable state packets since start
uint64 connections             # state-stream connections since start (1 + reconnects)
bool goal_active               # an execute_path goal is running
