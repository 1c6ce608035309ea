# TABLIS, the ride-on whole-body exoskeleton cockpit of thesis ch. 4, as one
# parametric description. sim/tablis/model.py turns it into a URDF (written
# under build/tablis/, keyed by the content hash) and a Pinocchio model; every
# key is checked there and a problem fails generation with the key named.
#
# Frames: the master frame is the base frame: x forward, y left, z up, origin
# on the virtual floor (z = 0) under the saddle. Lengths in m, masses in kg,
# angles in deg (converted to rad on load), torques in N m.
name: tablis

# Tab 4.2: 90 kg moving structure (saddle + torso + limbs), 124 kg with the
# base frame (the stand the cockpit is bolted to, fixed to the world).
total_mass_kg: 90.0
base_frame_mass_kg: 34.0
# Tab 4.2 height of the exoskeleton in its standing (stretched) posture.
standing_height_m: 1.9
# Peak torque = ratio x continuous (Tab 4.6 text: "2x or more with temperature monitoring").
peak_torque_ratio: 2.0
# How Tab 4.7's inertias become the joint armature: "tab_4_7" uses the
# thesis' totals as printed (rotor inertia x gear ratio); "n_squared" the
# physically reflected motor inertia J_rotor x N^2 (see README of sim/tablis).
armature_rule: tab_4_7

# The operator the cockpit is sized for (1.70 m adult; segment lengths are
# the usual fractions of stature: thigh 0.245 H, shank 0.246 H, upper arm
# 0.186 H, forearm + hand to grip 0.146 H + 0.04). The exoskeleton's limbs
# must be longer (thesis 4.3: elbows and knees stay bent, away from the
# stretched singularity), checked at generation.
operator:
  height_m: 1.70
  hip_height_m: 0.80          # hip joint centre when seated on the saddle, feet on the floor
  hip_half_width_m: 0.10      # hip joint centres at y = +-0.10 (aligned with the exoskeleton's)
  thigh_m: 0.42
  shank_m: 0.42
  ankle_height_m: 0.08
  shoulder_m: [0.0, 0.19, 1.35]   # left shoulder joint centre, seated (master frame)
  upper_arm_m: 0.32
  forearm_to_grip_m: 0.29

geometry:
  saddle_height_m: 0.72       # saddle surface, under the operator's ischia
  hip_height_m: 0.80          # exoskeleton hip yaw/roll/pitch axes intersect here ...
  hip_half_width_m: 0.10      # ... at y = +-0.10: on the operator's hip joint centres
  thigh_m: 0.50
  shank_m: 0.50
  ankle_to_sole_m: 0.10       # ankle pitch/roll axes to the pedal sole frame
  waist_height_m: 0.90        # waist yaw joint (upper body frame) above the floor
  shoulder_m: [-0.10, 0.28, 0.50]  # left shoulder axes from the waist joint (behind, outside the operator)
  upper_arm_m: 0.38
  forearm_m: 0.33             # elbow to wrist axes; the forearm points forward at q = 0
  wrist_to_grip_m: 0.08
  torso_top_m: 0.70           # top of the upper body frame above the waist joint
  link_radius_m: 0.04         # for inertia (solid cylinders) and the visuals

# Link masses (kg); left and right limbs are the same. Sum with the pelvis
# must be total_mass_kg. Motors sit near the proximal joints, so link COMs
# are at com_fraction of the link length from the proximal joint.
masses:
  pelvis: 24.0                # saddle, hip structure, onboard PC, power
  torso: 14.0                 # upper body frame, arm bases
  hip_yaw_link: 2.0
  hip_roll_link: 3.0
  thigh: 7.0
  shank: 5.0
  ankle_link: 1.2
  pedal_plate: 1.6
  pedal: 0.2                  # binding at the sole frame
  shoulder_pitch_link: 1.0
  shoulder_roll_link: 1.0
  upper_arm: 1.6
  forearm: 1.2
  wrist_yaw_link: 0.4
  wrist_pitch_link: 0.3
  wrist_roll_link: 0.3
  grip: 0.2
com_fraction: 0.4

# Motors (Tab 4.5 and Tab 4.6). continuous_torque_nm: max continuous motor
# torque; rotor_inertia_gcm2: Tab 4.5; mass_kg: Tab 4.5.
motors:
  ec90_flat_260w: {continuous_torque_nm: 0.964, rotor_inertia_gcm2: 5060, mass_kg: 0.98}
  ec90_flat_90w: {continuous_torque_nm: 0.533, rotor_inertia_gcm2: 3060, mass_kg: 0.60}
  ec4pole30_200w: {continuous_torque_nm: 0.0952, rotor_inertia_gcm2: 33.3, mass_kg: 0.30}

# The 14 joint kinds (27 joints: 6 per leg, waist yaw, 7 per arm). Limits are
# the left side's; the right side mirrors roll and yaw limits.
#   gear_ratio, motor: Tab 4.6 (continuous joint torque = motor torque x ratio)
#   rotor_inertia_gcm2: Tab 4.7 total (the armature with armature_rule tab_4_7)
#   coulomb_friction_nm, viscous_friction_nms: not given by the thesis;
#     assumed (order of the motor's no-load friction times the gear ratio,
#     spur gear + belt at 94 % efficiency, thesis 4.5.1)
#   forced_air: motor cooled by a fan (thesis 4.6.1: hip roll, hip pitch, knee)
joints:
  hip_yaw:        {axis: z, lower_deg: -45, upper_deg: 45, gear_ratio: 40.5, motor: ec90_flat_90w, rotor_inertia_gcm2: 128871, coulomb_friction_nm: 1.0, viscous_friction_nms: 0.5, velocity_radps: 6.0, forced_air: false}
  hip_roll:       {axis: x, lower_deg: -20, upper_deg: 45, gear_ratio: 68.5, motor: ec90_flat_90w, rotor_inertia_gcm2: 217845, coulomb_friction_nm: 1.5, viscous_friction_nms: 0.8, velocity_radps: 6.0, forced_air: true}
  hip_pitch:      {axis: y, lower_deg: -120, upper_deg: 30, gear_ratio: 68.5, motor: ec90_flat_260w, rotor_inertia_gcm2: 354845, coulomb_friction_nm: 2.0, viscous_friction_nms: 1.0, velocity_radps: 6.0, forced_air: true}
  knee_pitch:     {axis: y, lower_deg: 0, upper_deg: 150, gear_ratio: 67.5, motor: ec90_flat_260w, rotor_inertia_gcm2: 349785, coulomb_friction_nm: 2.0, viscous_friction_nms: 1.0, velocity_radps: 6.0, forced_air: true}
  ankle_pitch:    {axis: y, lower_deg: -60, upper_deg: 60, gear_ratio: 40.5, motor: ec90_flat_90w, rotor_inertia_gcm2: 128871, coulomb_friction_nm: 1.0, viscous_friction_nms: 0.4, velocity_radps: 6.0, forced_air: false}
  ankle_roll:     {axis: x, lower_deg: -30, upper_deg: 30, gear_ratio: 41.5, motor: ec90_flat_90w, rotor_inertia_gcm2: 131931, coulomb_friction_nm: 1.0, viscous_friction_nms: 0.4, velocity_radps: 6.0, forced_air: false}
  waist_yaw:      {axis: z, lower_deg: -60, upper_deg: 60, gear_ratio: 67.5, motor: ec90_flat_90w, rotor_inertia_gcm2: 211491, coulomb_friction_nm: 1.5, viscous_friction_nms: 0.8, velocity_radps: 4.0, forced_air: false}
  shoulder_pitch: {axis: y, lower_deg: -150, upper_deg: 60, gear_ratio: 154, motor: ec4pole30_200w, rotor_inertia_gcm2: 9428, coulomb_friction_nm: 0.3, viscous_friction_nms: 0.1, velocity_radps: 8.0, forced_air: false}
  shoulder_roll:  {axis: x, lower_deg: -20, upper_deg: 90, gear_ratio: 154, motor: ec4pole30_200w, rotor_inertia_gcm2: 9428, coulomb_friction_nm: 0.3, viscous_friction_nms: 0.1, velocity_radps: 8.0, forced_air: false}
  shoulder_yaw:   {axis: z, lower_deg: -90, upper_deg: 90, gear_ratio: 103, motor: ec4pole30_200w, rotor_inertia_gcm2: 6285, coulomb_friction_nm: 0.2, viscous_friction_nms: 0.05, velocity_radps: 8.0, forced_air: false}
  elbow_pitch:    {axis: y, lower_deg: -100, upper_deg: 80, gear_ratio: 103, motor: ec4pole30_200w, rotor_inertia_gcm2: 6285, coulomb_friction_nm: 0.2, viscous_friction_nms: 0.05, velocity_radps: 8.0, forced_air: false}
  wrist_yaw:      {axis: z, lower_deg: -90, upper_deg: 90, gear_ratio: 61.7, motor: ec4pole30_200w, rotor_inertia_gcm2: 3771, coulomb_friction_nm: 0.1, viscous_friction_nms: 0.02, velocity_radps: 8.0, forced_air: false}
  wrist_pitch:    {axis: y, lower_deg: -60, upper_deg: 60, gear_ratio: 44.1, motor: ec4pole30_200w, rotor_inertia_gcm2: 2694, coulomb_friction_nm: 0.08, viscous_friction_nms: 0.02, velocity_radps: 8.0, forced_air: false}
  wrist_roll:     {axis: x, lower_deg: -60, upper_deg: 60, gear_ratio: 44.1, motor: ec4pole30_200w, rotor_inertia_gcm2: 2694, coulomb_friction_nm: 0.08, viscous_friction_nms: 0.02, velocity_radps: 8.0, forced_air: false}

# Home posture: where the end effectors rest (master frame, level, x
# forward); the joint angles are solved at generation. The feet rest on the
# virtual floor z = 0, 0.34 m apart (outside the 0.3 m foot-avoidance gap).
home:
  left_foot_m: [0.05, 0.17, 0.0]
  left_hand_m: [0.30, 0.28, 1.05]
