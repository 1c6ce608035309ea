# bilateral_two_host on one host (no root needed): the same nodes on loopback.
# The slave's chain keeps /clock; the master's side runs on /master/clock
# (tablis_sim publishes it, tablis_controller and the prober are remapped to
# it). The link between the two sides is applied in sim time by the stages
# that receive its streams (--link PROFILE, default ideal: no delay), exactly
# as across the two emulated hosts: with the same profile and seed both
# graphs compute the same bits.
#   ./bringup_scripts/teleop run --graph bilateral_local --duration 20 --record runs/bilateral_local
#   ./bringup_scripts/teleop run --graph bilateral_local --link delay_150ms --duration 20
name: bilateral_local
description: TABLIS master (walking) + humanoid slave on one host, lockstep, the link in sim time.
clock: lockstep
link: {profile: ideal}
nodes:
  - name: humanoid_sim
    executable: sim.nodes.humanoid_sim
    params: {mode: lockstep, scene: flat}
    outputs: [/slave/sensors]
  - name: slave_stabilizer
    executable: tablis_teleop.nodes.slave_stabilizer
    params: {use_floor_heights: true}
    outputs: [/slave/joint_command]
  - name: ik_smoother
    executable: tablis_teleop.nodes.ik_smoother
    # Restarted (as balance_assist and floor_height_detector), it rejoins the chain
    # at the stamp it is asked for: SIGKILLed mid-walk, the robot's joint targets
    # stay within 1e-3 rad of the unfaulted walk (teleop bench faults). The sims,
    # the stabilizer and the tracker are not restarted: a new sim is a new world at
    # t = 0; the others' state (integrators, sync) would be lost.
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
  - name: balance_assist
    executable: tablis_teleop.nodes.balance_assist
    params: {use_floor_heights: true}
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
  - name: floor_height_detector
    executable: tablis_teleop.nodes.floor_height_detector
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
  # Mode manager: serves /teleop/set_mode (SetTeleopMode), publishes /teleop/mode;
  # UNKNOWN_TERRAIN sets balance_assist's unknown_terrain parameter.
  - name: teleop_mode
    executable: tablis_teleop.nodes.teleop_mode
    # (no readiness output: /teleop/mode is latched, published once at start)
    params: {initial_state: SYNC, balance_node: balance_assist}
    # Restarted, it resumes the mode it kept in the run's state/ (an ESTOP stays one).
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
  - name: operator_tracker
    executable: tablis_teleop.nodes.operator_tracker
    params: {source: tablis}
    outputs: [/operator/targets]
  - name: tablis_sim
    executable: sim.tablis.nodes.tablis_sim
    params: {mode: lockstep, intent: walk_forward, intent_repeat: true, foot_load_n: 150.0,
             step_length_m: 0.1, gait_period_s: 3.2, intent_start_s: 9.0,
             clock_topic: /master/clock}
    outputs: [/master/joint_states]
  - name: tablis_controller
    executable: tablis_teleop.nodes.tablis_controller
    remaps: {/clock: /master/clock}
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
    outputs: [/master/state, /master/haptic_state]
  - name: boundary_prober
    executable: tablis_teleop.nodes.delay_prober
    remaps: {/clock: /master/clock}
    params_files: [config/params/delay_prober.yaml]
    params: {role: boundary, segments: [master, slave]}
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
    outputs: [/delay/statistics]
