# Thesis ch. 5-6 (Fig 5.3, 6.2-6.4): the whole bilateral system on two
# emulated hosts joined by the Wi-Fi-like link (profile from the command line).
#   master: TABLIS in PyBullet with a virtual operator walking forward, the
#           1 kHz Eq 5.1 torque controller (virtual floor, odometry, force
#           feedback from the slave's limb wrenches), the delay prober at the
#           boundary (master segment local, slave segment across the link);
#   slave:  the humanoid in PyBullet, its stabilizer, the IK/smoother, the
#           balance assist, the floor-height detector and the operator
#           tracker fed by /master/state (source tablis: world-frame hands and
#           feet from the master's odometry; COM target from the support feet).
#   ./bringup_scripts/teleop run --graph bilateral_two_host --link nominal --duration 20 --record runs/bilateral
#
# Time. Each host runs its own lockstep sim with its own clock topic
# (hosts.*.clock_topic: every node of the host gets /clock:=<it>). The link
# profile is applied in sim time by the stages that receive its streams (the
# slave's tracker: /master/state; the master's controller: /slave/limb_wrenches
# and /slave/floor_heights; the probers), while the DDS traffic itself crosses
# the emulated link between the namespaces (unimpaired): a 150 ms delay is
# 150 ms of the robot's time at any real-time factor, and a run can be repeated
# bit for bit (orchestrator/run.py, "Link time"). Per-host runs on two real
# machines (--only-host) keep wall time: the network delays the traffic and
# tablis_sim paces itself on the slave's clock heard over it
# (pace_clock_topic, max_lead_s).
name: bilateral_two_host
description: TABLIS master (walking) on one host, humanoid slave on the other, lockstep each, link between.
clock: lockstep
hosts:
  master: {address: 10.231.0.1/24, clock_topic: /master/clock}
  slave: {address: 10.231.0.2/24, clock_topic: /slave/clock}
link: {profile: nominal}
# Readiness outputs: a topic graph_monitor first finds through a subscriber
# (before its publisher exists) is watched at once and recorded as soon as
# its publisher, one of the host's recorded nodes, shows up.
nodes:
  # The trust boundary: every other node discovers only its own host; each
  # host's gateway is its one participant on the link and forwards exactly
  # these topics, signed with the link key (nodes/link_gateway.py; QoS classes
  # there). A process elsewhere on the network reaches no robot topic.
  - name: slave_gateway
    executable: tablis_teleop.nodes.link_gateway
    host: slave
    params:
      host: slave
      peer: master
      send: ["/slave/limb_wrenches tablis_interfaces/msg/LimbWrenches link",
             "/slave/floor_heights tablis_interfaces/msg/FloorHeights link",
             "/slave/clock rosgraph_msgs/msg/Clock pace",
             "/teleop/mode tablis_interfaces/msg/TeleopMode mode",
             "/delay/probe/slave/back tablis_interfaces/msg/DelayProbe probe"]
      receive: ["/master/state tablis_interfaces/msg/MasterState link",
                "/delay/probe/slave/out tablis_interfaces/msg/DelayProbe probe"]
      # Mode requests from the master host (teleop mode ... there) reach teleop_mode here.
      call: ["/teleop/set_mode tablis_interfaces/srv/SetTeleopMode"]
  - name: master_gateway
    executable: tablis_teleop.nodes.link_gateway
    host: master
    params:
      host: master
      peer: slave
      send: ["/master/state tablis_interfaces/msg/MasterState link",
             "/delay/probe/slave/out tablis_interfaces/msg/DelayProbe probe"]
      receive: ["/slave/limb_wrenches tablis_interfaces/msg/LimbWrenches link",
                "/slave/floor_heights tablis_interfaces/msg/FloorHeights link",
                "/slave/clock rosgraph_msgs/msg/Clock pace",
                "/teleop/mode tablis_interfaces/msg/TeleopMode mode",
                "/delay/probe/slave/back tablis_interfaces/msg/DelayProbe probe"]
      serve: ["/teleop/set_mode tablis_interfaces/srv/SetTeleopMode"]
  # Slave first: its sim owns the clock the master paces itself on.
  - name: humanoid_sim
    executable: sim.nodes.humanoid_sim
    host: slave
    params: {mode: lockstep, scene: flat}
    outputs: [/slave/sensors]
  - name: slave_stabilizer
    executable: tablis_teleop.nodes.slave_stabilizer
    host: slave
    params: {use_floor_heights: true}
    outputs: [/slave/stabilizer_state]
  - name: ik_smoother
    executable: tablis_teleop.nodes.ik_smoother
    host: slave
    # Restarted, it rejoins where it left off (bilateral_local.yaml, teleop bench faults).
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
  - name: balance_assist
    executable: tablis_teleop.nodes.balance_assist
    host: slave
    params: {use_floor_heights: true}
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
  - name: floor_height_detector
    executable: tablis_teleop.nodes.floor_height_detector
    host: slave
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
  # Mode manager: serves /teleop/set_mode (SetTeleopMode), publishes /teleop/mode;
  # UNKNOWN_TERRAIN sets balance_assist's unknown_terrain parameter.
  - name: teleop_mode
    executable: tablis_teleop.nodes.teleop_mode
    host: slave
    # (no readiness output: /teleop/mode is latched, published once at start)
    params: {initial_state: SYNC, balance_node: balance_assist}
    # Restarted, it resumes the mode it kept in the run's state/ (an ESTOP stays one).
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
  - name: operator_tracker
    executable: tablis_teleop.nodes.operator_tracker
    host: slave
    params: {source: tablis}
    outputs: [/operator/status]
  - name: tablis_sim
    executable: sim.tablis.nodes.tablis_sim
    host: master
    # The virtual operator presses a stance foot with 150 N (thesis: ~200 N from
    # the virtual floor), above the tracker's 50 N landing threshold; walks slowly
    # (0.1 m per 1.6 s step) and only after intent_start_s, once the tracker's
    # countdown (5 s) and blend (1 s) are over: the tracker takes the operator's
    # initial pose at the end of its countdown, which must be a standing one.
    params: {mode: lockstep, intent: walk_forward, intent_repeat: true, foot_load_n: 150.0,
             step_length_m: 0.1, gait_period_s: 3.2, intent_start_s: 9.0,
             pace_clock_topic: /slave/clock, max_lead_s: 0.02}
    outputs: [/master/joint_states]
  - name: tablis_controller
    executable: tablis_teleop.nodes.tablis_controller
    host: master
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
    outputs: [/master/haptic_state]
  # The boundary sits on the master host: the master segment (tablis_controller's
  # reflector) is local, the slave segment (slave_stabilizer's) crosses the link twice.
  - name: boundary_prober
    executable: tablis_teleop.nodes.delay_prober
    host: master
    params_files: [config/params/delay_prober.yaml]
    params: {role: boundary, segments: [master, slave], link_segments: [slave]}
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
    outputs: [/delay/statistics]
