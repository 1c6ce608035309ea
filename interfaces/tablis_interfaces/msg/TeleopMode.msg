# The slave side's teleoperation mode (teleop_mode node, /teleop/mode, reliable +
# transient local: a late subscriber gets the current mode at once). Published
# at start and after every request to /teleop/set_mode. Consumers (IK for the
# dual-arm constraint, balance assist, master display) read it from here.
uint8 IDLE = 0                     # robot holds its initial posture, operator not followed
uint8 SYNC = 1                     # master-slave synchronisation running
uint8 HOLD = 4                     # freeze targets, keep a safe double-support posture
uint8 ESTOP = 5                    # emergency stop: hold posture, zero force feedback

std_msgs/Header header             # stamp: node clock (sim time in lockstep) of the last request
uint8 state                        # IDLE, SYNC, HOLD or ESTOP (same values as SetTeleopMode)
bool dual_arm                      # task-oriented dual-arm option (relative hand pose fixed)
bool unknown_terrain               # unknown-terrain option (slow landing, low COM cut-off)
string reason                      # the last accepted change, or why the last request was refused
bool last_request_refused          # the last request was refused (reason says why)
uint32 accepted_changes            # requests that changed the mode since start
uint32 refused_requests            # requests refused since start
