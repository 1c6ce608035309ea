# Thesis 3.6 (Fig 3.16-3.19): the unilateral whole-body master-slave system.
# Operator motion (a scenario, or a replayed tracker recording) -> bipedal
# dynamics assist -> whole-body IK + spline smoother -> the robot's own
# stabilizer -> the humanoid in PyBullet. One process per node, lockstep on
# the sim's clock: every stage handles the sample stamped t before the sim
# steps to t + 2 ms, so a run gives the same result on a slow machine.
#   ./bringup_scripts/teleop run --graph unilateral --scenario walk_forward --record runs/walk
name: unilateral
description: Operator tracker -> balance assist -> IK/smoother -> stabilizer -> humanoid sim (lockstep).
clock: lockstep
nodes:
  - name: humanoid_sim
    executable: sim.nodes.humanoid_sim
    params: {mode: lockstep, scene: flat}
    outputs: [/slave/sensors]
  - name: slave_stabilizer
    executable: tablis_teleop.nodes.slave_stabilizer
    outputs: [/slave/joint_command]
  - name: ik_smoother
    executable: tablis_teleop.nodes.ik_smoother
    # Restarted, it rejoins where it left off (bilateral_local.yaml, teleop bench faults).
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
  - name: balance_assist
    executable: tablis_teleop.nodes.balance_assist
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
  - name: operator_tracker
    executable: tablis_teleop.nodes.operator_tracker
    params: {source: scenario, scenario: standing_idle}
    outputs: [/operator/targets]
