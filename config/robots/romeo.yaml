# Romeo (Aldebaran/SoftBank), small model from example-robot-data 6.0.0: a
# 1.4 m, 40 kg humanoid with 31 joints. Second robot loaded through the same
# code as talos.yaml (same schema, see talos.yaml for the meaning of each key).
# Units: m, rad, rad/s, m/s; weights multiply squared errors in m^2 or rad^2.
name: romeo

urdf: example-robot-data/robots/romeo_description/urdf/romeo_small.urdf

locked_joints: []

frames:
  left_foot: l_sole        # sole surface
  right_foot: r_sole
  left_hand: l_gripper     # hand tool frame
  right_hand: r_gripper
  head: gaze               # camera frame between the eyes, x forward
  base: body               # floating-base body (pelvis)

# Thesis layout (Fig 3.5/3.6); same weights as Talos.
constraints:
  left_foot:  {rows: [x, y, z, rx, ry, rz], weights: [1000, 1000, 1000, 100, 100, 100]}
  right_foot: {rows: [x, y, z, rx, ry, rz], weights: [1000, 1000, 1000, 100, 100, 100]}
  left_hand:  {rows: [x, y, z, rx, ry, rz], weights: [1.0, 1.0, 1.0, 0.1, 0.1, 0.1]}
  right_hand: {rows: [x, y, z, rx, ry, rz], weights: [1.0, 1.0, 1.0, 0.1, 0.1, 0.1]}
  head:       {rows: [ry, rz], weights: [0.1]}
  base:       {rows: [rx, ry, rz], weights: [10.0]}
  com:        {rows: [x, y, z], weights: [1000]}
  # Arm joint references (thesis: arms only). Weaker than Talos' 1e-5: with
  # Romeo's shorter arms 1e-5 let them bias reachable hand targets by ~1 mm.
  joint_reference:
    joints: [LShoulderPitch, LShoulderYaw, LElbowRoll, LElbowYaw, LWristRoll, LWristYaw, LWristPitch,
             RShoulderPitch, RShoulderYaw, RElbowRoll, RElbowYaw, RWristRoll, RWristYaw, RWristPitch]
    weight: 2.0e-6

joint_weights:
  default: 1.0
  joints: {TrunkYaw: 10.0}

# URDF limits less 0.02 rad; knees kept >= 0.1 rad bent (stretched-leg singularity).
joint_limit_margin_rad: 0.02
joint_limits_rad:
  LKneePitch: [0.1, 1.98]
  RKneePitch: [0.1, 1.98]

# 0.6 x URDF <limit velocity> (hip yaw only 0.32 rad/s in the URDF).
v_avg:
  fraction_of_urdf_limit: 0.6
  base_translation_mps: 1.0
  base_rotation_radps: 2.0

# SRDF "half_sitting" (romeo_description/srdf/romeo_small.srdf): knees 0.70 rad.
initial_posture:
  joints_rad:
    LHipPitch: -0.3490658
    LKneePitch: 0.6981317
    LAnklePitch: -0.3490658
    RHipPitch: -0.3490658
    RKneePitch: 0.6981317
    RAnklePitch: -0.3490658
    LShoulderPitch: 1.5
    LShoulderYaw: 0.6
    LElbowRoll: -0.5
    LElbowYaw: -1.05
    LWristRoll: -0.4
    LWristYaw: -0.3
    LWristPitch: -0.2
    RShoulderPitch: 1.5
    RShoulderYaw: -0.6
    RElbowRoll: 0.5
    RElbowYaw: 1.05
    RWristRoll: -0.4
    RWristYaw: -0.3
    RWristPitch: -0.2

# Foot size from the SRDF <specificities><feet> (0.1935 x 0.121 m), centred
# under the ankle, in the sole frames, counter-clockwise.
sole_polygons_m:
  left_foot:  [[-0.09675, -0.0605], [0.09675, -0.0605], [0.09675, 0.0605], [-0.09675, 0.0605]]
  right_foot: [[-0.09675, -0.0605], [0.09675, -0.0605], [0.09675, 0.0605], [-0.09675, 0.0605]]
