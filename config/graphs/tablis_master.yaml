# The TABLIS master side alone (issue 7, thesis ch. 4-5): the exoskeleton
# cockpit with its virtual operator in PyBullet and the 1 kHz Eq 5.1 torque
# controller, in lockstep (tablis_sim owns /clock and steps when the torque
# command of the step has arrived). No slave yet: /slave/limb_wrenches is
# absent, so f_slave stays zero; the virtual floor and odometry run.
name: tablis_master
description: TABLIS sim + virtual operator (walking forward) + tablis_controller, lockstep.
clock: lockstep
nodes:
  - name: tablis_sim
    executable: sim.tablis.nodes.tablis_sim
    params: {mode: lockstep, intent: walk_forward, intent_repeat: true}
    outputs: [/master/joint_states, /clock]
  - name: tablis_controller
    executable: tablis_teleop.nodes.tablis_controller
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
    outputs: [/master/joint_torque_command, /master/state, /master/haptic_state]
