# The slave robot alone, in lockstep: the PyBullet humanoid, its stabilizer,
# and a scripted whole-body command (standing still by default; sway or one
# step with --set command.motion.name=sway|step) standing in for
# operator_tracker -> balance_assist -> ik_smoother. The sim publishes /clock;
# every node runs on sim time (clock: lockstep).
name: slave_sim
description: Slave humanoid (PyBullet, Talos) + slave_stabilizer + a scripted standing command, lockstep.
clock: lockstep
nodes:
  - name: humanoid_sim
    executable: sim.nodes.humanoid_sim
    params: {scene: flat, mode: lockstep}
    outputs: [/slave/sensors, /slave/ground_truth]
  - name: slave_stabilizer
    executable: tablis_teleop.nodes.slave_stabilizer
    outputs: [/slave/joint_command, /slave/stabilizer_state]
  - name: command
    executable: sim.nodes.scripted_command
    params: {motion: {name: stand}}
    outputs: [/slave/whole_body_command]
