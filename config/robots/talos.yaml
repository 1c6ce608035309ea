# Talos (PAL Robotics), reduced model from example-robot-data 6.0.0: a
# life-size humanoid (1.75 m, 90 kg, 30 IK joints) standing in for JAXON.
# Read by tablis_teleop.core.kinematics.robot_model.load_robot; every key is
# checked against the URDF at load time (unknown keys, frames and joints are
# rejected with the key named).
# Units: m, rad, rad/s, m/s. Weights are dimensionless multipliers of
# squared errors in m^2 (translation rows) or rad^2 (rotation rows).
name: talos

# Relative to the example-robot-data share dir (site-packages/cmeel.prefix/share),
# else to the repository root, else to this file.
urdf: example-robot-data/robots/talos_data/robots/talos_reduced.urdf

# Grippers do not take part in whole-body IK; held at their initial value.
locked_joints: [gripper_left_joint, gripper_right_joint]

frames:
  left_foot: left_sole_link          # sole surface, 0.107 m below the ankle
  right_foot: right_sole_link
  left_hand: wrist_left_ft_tool_link  # wrist F/T sensor tool frame (hand wrenches are measured here)
  right_hand: wrist_right_ft_tool_link
  head: head_2_link                  # after head pitch (head_1) and yaw (head_2); x forward
  base: base_link                    # pelvis = floating-base body

# W_p and row selection (thesis Fig 3.5/3.6). Rows: x y z = translation along
# world axes (m); rx ry rz = rotation about the frame's own axes (rad,
# angle-axis). Rows not listed are deleted. Feet and COM high, hands and
# head low, so balance wins when constraints conflict (thesis 3.4.1).
constraints:
  left_foot:  {rows: [x, y, z, rx, ry, rz], weights: [1000, 1000, 1000, 100, 100, 100]}
  right_foot: {rows: [x, y, z, rx, ry, rz], weights: [1000, 1000, 1000, 100, 100, 100]}
  left_hand:  {rows: [x, y, z, rx, ry, rz], weights: [1.0, 1.0, 1.0, 0.1, 0.1, 0.1]}
  right_hand: {rows: [x, y, z, rx, ry, rz], weights: [1.0, 1.0, 1.0, 0.1, 0.1, 0.1]}
  head:       {rows: [ry, rz], weights: [0.1]}        # pitch + yaw only
  base:       {rows: [rx, ry, rz], weights: [10.0]}   # rotation only
  com:        {rows: [x, y, z], weights: [1000]}
  # Joint references for the arms (thesis: arms only). Small weight: they act
  # in the arms' null space (elbow swivel) and bias reachable hand targets by < 0.1 mm.
  # Targets default to the initial posture below.
  joint_reference:
    joints: [arm_left_1_joint, arm_left_2_joint, arm_left_3_joint, arm_left_4_joint,
             arm_left_5_joint, arm_left_6_joint, arm_left_7_joint,
             arm_right_1_joint, arm_right_2_joint, arm_right_3_joint, arm_right_4_joint,
             arm_right_5_joint, arm_right_6_joint, arm_right_7_joint]
    weight: 1.0e-5

# W_q (Eq 3.15): larger = that DOF moves less. Torso stiffened as the thesis
# suggests (keeps the upper body upright; the legs and base do the work).
joint_weights:
  default: 1.0
  base_translation: 1.0
  base_rotation: 1.0
  joints: {torso_1_joint: 10.0, torso_2_joint: 10.0}

# URDF limits, tightened by 0.02 rad so the PD-controlled simulator does not
# hit the hard stops. Knees: at least 0.1 rad bent so the legs never reach the
# stretched singularity.
joint_limit_margin_rad: 0.02
joint_limits_rad:
  leg_left_4_joint: [0.1, 2.6]
  leg_right_4_joint: [0.1, 2.6]

# V_avg of Eq 3.32: 0.6 x URDF <limit velocity> (legs 3.9-7 rad/s, arms
# 1.8-4.6, head 1.0); the re-planned spline peaks at ~1.5 V_avg < the limit.
v_avg:
  fraction_of_urdf_limit: 0.6
  base_translation_mps: 1.0
  base_rotation_radps: 2.0

# Legs: SRDF "half_sitting" (talos_data/srdf/talos.srdf), bent knees
# (0.86 rad) away from the stretched-leg singularity; ankle roll 0 (SRDF:
# -0.0017) so the soles are level. Arms: not the SRDF's (hanging, 0.15 rad
# from the shoulder-roll limit, where hand tracking gets stuck at that limit:
# 40 mm lag in `teleop bench ik`) but abducted 0.35 rad with the elbows bent
# 1.0 rad, hands in front of the hips like an operator holding the grips
# (0.08 mm worst lag). The base is placed so the soles' midpoint is at the origin.
initial_posture:
  joints_rad:
    leg_left_3_joint: -0.411354
    leg_left_4_joint: 0.859395
    leg_left_5_joint: -0.448041
    leg_right_3_joint: -0.411354
    leg_right_4_joint: 0.859395
    leg_right_5_joint: -0.448041
    torso_2_joint: 0.006761
    arm_left_2_joint: 0.35
    arm_left_4_joint: -1.0
    arm_right_2_joint: -0.35
    arm_right_4_joint: -1.0

# Sole polygons in the sole frames (x forward, y left), counter-clockwise:
# the 0.21 x 0.13 m foot collision box of talos_reduced_box.urdf, centred
# under the ankle.
sole_polygons_m:
  left_foot:  [[-0.105, -0.065], [0.105, -0.065], [0.105, 0.065], [-0.105, 0.065]]
  right_foot: [[-0.105, -0.065], [0.105, -0.065], [0.105, 0.065], [-0.105, 0.065]]
