# Unitree G1 (29 DOF, rev 1.0, no hands) from example-robot-data 6.0.0: a
# small humanoid, 1.32 m tall (sole to head top with straight legs: mesh
# top 0.531 m above the pelvis, soles 0.792 m below it) and 33.3 kg
# (pinocchio.computeTotalMass of this URDF), all 29 joints in the IK.
# Same schema as talos.yaml (see there for the meaning of each key).
# Units: m, rad, rad/s, m/s; weights multiply squared errors in m^2 or rad^2.
name: g1

urdf: example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf

# No grippers in this variant: nothing to lock.
locked_joints: []

# The URDF's feet end at the ankle-roll links (origin at the ankle) and the
# head is one rigid link on the torso whose origin sits at the waist, so the
# sole and gaze frames are added here.
extra_frames:
  # Sole surface: bottom of the four foot collision spheres (centres 0.030 m
  # below the ankle-roll origin, radius 0.005 m); the foot mesh bottom is
  # at -0.0354 m.
  left_sole: {parent: left_ankle_roll_link, xyz_m: [0.0, 0.0, -0.035]}
  right_sole: {parent: right_ankle_roll_link, xyz_m: [0.0, 0.0, -0.035]}
  # D435 head camera position, without its 0.83 rad downward tilt: x forward.
  gaze: {parent: head_link, xyz_m: [0.05366, 0.01753, 0.47387]}

frames:
  left_foot: left_sole
  right_foot: right_sole
  left_hand: left_rubber_hand   # palm base, 0.0415 m past the wrist-yaw joint; x along the forearm
  right_hand: right_rubber_hand
  head: gaze                    # fixed to the torso: the G1 has no neck
  base: pelvis                  # floating-base body

# Thesis layout and Talos' weights. The head has no joints of its own, so its
# pitch/yaw rows turn the waist (yaw +-2.6, pitch +-0.52 rad); the base
# rotation rows (10) keep the pelvis upright meanwhile.
constraints:
  left_foot:  {rows: [x, y, z, rx, ry, rz], weights: [1000, 1000, 1000, 100, 100, 100]}
  right_foot: {rows: [x, y, z, rx, ry, rz], weights: [1000, 1000, 1000, 100, 100, 100]}
  left_hand:  {rows: [x, y, z, rx, ry, rz], weights: [1.0, 1.0, 1.0, 0.1, 0.1, 0.1]}
  right_hand: {rows: [x, y, z, rx, ry, rz], weights: [1.0, 1.0, 1.0, 0.1, 0.1, 0.1]}
  head:       {rows: [ry, rz], weights: [0.1]}
  base:       {rows: [rx, ry, rz], weights: [10.0]}
  com:        {rows: [x, y, z], weights: [1000]}
  # Arm joint references (thesis: arms only). 2e-6 as for Romeo: with the
  # G1's short arms (0.19 + 0.23 m) Talos' 1e-5 biased reachable hand
  # targets by up to 0.18 mm, 2e-6 by < 0.04 mm.
  joint_reference:
    joints: [left_shoulder_pitch_joint, left_shoulder_roll_joint, left_shoulder_yaw_joint,
             left_elbow_joint, left_wrist_roll_joint, left_wrist_pitch_joint, left_wrist_yaw_joint,
             right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint,
             right_elbow_joint, right_wrist_roll_joint, right_wrist_pitch_joint, right_wrist_yaw_joint]
    weight: 2.0e-6

# Waist stiffened like Talos' torso: the legs and base do the work.
joint_weights:
  default: 1.0
  joints: {waist_yaw_joint: 10.0, waist_roll_joint: 10.0, waist_pitch_joint: 10.0}

# URDF limits less 0.02 rad. Knees at least 0.1 rad bent (the URDF allows
# -0.087: past the stretched singularity). Elbows: the URDF's 0 has the
# forearm forward and the arm is straight at 1.385 rad, yet it allows 2.094
# (0.7 rad of hyperextension an operator cannot show); stop just short of
# straight, as Talos' elbow limit does.
joint_limit_margin_rad: 0.02
joint_limits_rad:
  left_knee_joint: [0.1, 2.8798]
  right_knee_joint: [0.1, 2.8798]
  left_elbow_joint: [-1.0472, 1.365]
  right_elbow_joint: [-1.0472, 1.365]

# Adapted: 0.2 (not Talos' 0.6) x URDF <limit velocity>. The G1's are motor
# ratings (legs 20-32, arms 37, wrists 22 rad/s), 5-10x Talos'; 0.2 gives
# 4-7.4 rad/s averages (spline peaks ~1.5x that), still above Talos'.
v_avg:
  fraction_of_urdf_limit: 0.2
  base_translation_mps: 1.0
  base_rotation_radps: 2.0

# No SRDF ships for the G1. Legs: knees 0.6 rad bent (Talos 0.86, Romeo
# 0.70), hip pitch chosen so the ankle is under the hip, ankle pitch
# -(hip + knee) so the soles are level; pelvis 0.76 m above the floor, COM
# 0.04 m ahead of the ankles (sole polygon centre: 0.035 m). Arms: abducted
# 0.2 rad, elbows 0.6 (1.0 rad short of straight, like Talos'), hands in
# front of the hips like an operator holding the grips. The base is placed
# so the soles' midpoint is at the origin.
initial_posture:
  joints_rad:
    left_hip_pitch_joint: -0.28
    left_knee_joint: 0.6
    left_ankle_pitch_joint: -0.32
    right_hip_pitch_joint: -0.28
    right_knee_joint: 0.6
    right_ankle_pitch_joint: -0.32
    left_shoulder_roll_joint: 0.2
    left_elbow_joint: 0.6
    right_shoulder_roll_joint: -0.2
    right_elbow_joint: 0.6

# Sole polygons in the sole frames (x forward, y left), counter-clockwise:
# the contact points of the four foot collision spheres (heel x = -0.05,
# y = +-0.025; toe x = 0.12, y = +-0.03): a 0.17 m long trapezoid, 0.05-0.06 m
# wide, reaching further forward than back (foot mesh: x -0.066..0.142,
# y +-0.038).
sole_polygons_m:
  left_foot:  [[-0.05, -0.025], [0.12, -0.03], [0.12, 0.03], [-0.05, 0.025]]
  right_foot: [[-0.05, -0.025], [0.12, -0.03], [0.12, 0.03], [-0.05, 0.025]]
