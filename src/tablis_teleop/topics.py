"""The ROS names of the graphs: every topic (and the mode service), written once.

Nodes, the orchestrator, the analysis and the benchmarks import these instead
of writing the names. Plain strings, no rclpy: ``core/`` and the bag analysis
may import this module. The graphs' YAML (``config/graphs/``) remaps some of
them per host (``/clock`` to a host's ``clock_topic``); the names here are the
ones the code uses before remapping. Message types are ``tablis_interfaces/msg``
unless a package is named.
"""

from __future__ import annotations

# --- Operator ------------------------------------------------------------------
#: WholeBodyTargets, from operator_tracker: the operator's intent in the robot's world.
OPERATOR_TARGETS = "/operator/targets"
#: diagnostic_msgs/DiagnosticArray, from operator_tracker: phase, dropout, rejections.
OPERATOR_STATUS = "/operator/status"
#: JSON OperatorSample, the tracker channel of a replay MCAP (written by
#: core/operator/replay.write_mcap, read by operator_tracker's replay source; no
#: graph node publishes it).
OPERATOR_TRACKER_SAMPLES = "/operator/tracker_samples"

# --- Slave chain ---------------------------------------------------------------
#: SlaveSensors, from humanoid_sim: joints, IMU, foot and hand wrenches (every 2 ms).
SLAVE_SENSORS = "/slave/sensors"
#: SlaveGroundTruth, from humanoid_sim: base pose, COM, fall state (evaluation only).
SLAVE_GROUND_TRUTH = "/slave/ground_truth"
#: LimbWrenches, from humanoid_sim: the four limb wrenches, force feedback to the master.
SLAVE_LIMB_WRENCHES = "/slave/limb_wrenches"
#: WholeBodyTargets, from balance_assist: the operator targets made dynamically feasible.
SLAVE_ASSISTED_TARGETS = "/slave/assisted_targets"
#: BalanceState, from balance_assist: PSR, DCM, extended DCM, CCM, ZMPs, feet.
SLAVE_BALANCE_STATE = "/slave/balance_state"
#: WholeBodyCommand, from ik_smoother (or sim's scripted_command): smoothed joints, ZMP ref.
SLAVE_WHOLE_BODY_COMMAND = "/slave/whole_body_command"
#: IkState, from ik_smoother: residuals, iterations, compute time.
SLAVE_IK_STATE = "/slave/ik_state"
#: WholeBodyCommand, from slave_stabilizer: the final joint command humanoid_sim applies.
SLAVE_JOINT_COMMAND = "/slave/joint_command"
#: StabilizerState, from slave_stabilizer: ZMP / DCM errors, compliance, mode, counters.
SLAVE_STABILIZER_STATE = "/slave/stabilizer_state"
#: FloorHeights, from floor_height_detector: the floor under each slave foot.
SLAVE_FLOOR_HEIGHTS = "/slave/floor_heights"

# --- Master --------------------------------------------------------------------
#: sensor_msgs/JointState, from tablis_sim: TABLIS' joint positions and velocities.
MASTER_JOINT_STATES = "/master/joint_states"
#: sensor_msgs/JointState (effort = torque, N m), from tablis_controller to tablis_sim.
MASTER_JOINT_TORQUE_COMMAND = "/master/joint_torque_command"
#: MasterState, from tablis_controller: end-effector poses, odometry, virtual floor.
MASTER_STATE = "/master/state"
#: HapticState, from tablis_controller: every Eq 5.1 term, feedback age.
MASTER_HAPTIC_STATE = "/master/haptic_state"
#: MotorThermalState, from tablis_controller.
MASTER_MOTOR_THERMAL = "/master/motor_thermal"
#: VirtualOperatorState, from tablis_sim: the virtual operator's intent and what it feels.
MASTER_VIRTUAL_OPERATOR = "/master/virtual_operator"

# --- Mode ----------------------------------------------------------------------
#: TeleopMode (reliable, transient local), from teleop_mode: state and options.
TELEOP_MODE = "/teleop/mode"
#: Service tablis_interfaces/srv/SetTeleopMode, served by teleop_mode.
TELEOP_SET_MODE = "/teleop/set_mode"

# --- Delay and link ------------------------------------------------------------
#: The delay prober's namespace (the analysis tells its wall-time stamps apart by it).
DELAY_PREFIX = "/delay/"
#: DelayStatistics, from delay_prober (boundary): one window per segment and clock.
DELAY_STATISTICS = "/delay/statistics"
#: DelayProbe, from delay_prober (boundary): each completed probe.
DELAY_COMPLETED = "/delay/completed"
#: LinkGatewayStatus, from link_gateway (local only): frames sent, accepted, rejected.
LINK_STATUS = "/link/status"


def delay_probe_topics(segment: str) -> tuple[str, str]:
    """(outgoing, returning) DelayProbe topics of one delay segment.

    delay_prober (boundary) sends on the first; the segment's ProbeReflector
    answers on the second.
    """
    return f"{DELAY_PREFIX}probe/{segment}/out", f"{DELAY_PREFIX}probe/{segment}/back"


def link_frame_topic(host: str, stream: str) -> str:
    """LinkFrame topic on the link of ``host``'s gateway (``stream``: reliable | best_effort)."""
    return f"/link/{host}/{stream}"


# --- Clock ---------------------------------------------------------------------
#: rosgraph_msgs/Clock, from the lockstep sim (humanoid_sim; tablis_sim's clock_topic).
CLOCK = "/clock"
#: rosgraph_msgs/Clock, the slave host's clock in the two-host graph
#: (hosts.slave.clock_topic: its nodes get /clock remapped to it).
SLAVE_CLOCK = "/slave/clock"
#: rosgraph_msgs/Clock, the master host's clock in the bilateral graphs (hosts.master.clock_topic).
MASTER_CLOCK = "/master/clock"
