# State of the slave stabilizer (the robot's own balance controller, in the
# role of hrpsys' Stabilizer on JAXON, thesis 3.6.2). World frame.
uint8 MODE_ACTIVE = 0              # following the whole-body command
uint8 MODE_HOLDING = 1             # command stale: moving to / holding the safe double-support posture
uint8 MODE_RESUMING = 2            # command back: blending from the hold posture to the command
uint8 MODE_PASSTHROUGH = 3         # feedback disabled (enabled:=false): the command goes out unchanged

uint8 SUPPORT_NONE = 0
uint8 SUPPORT_LEFT = 1
uint8 SUPPORT_RIGHT = 2
uint8 SUPPORT_DOUBLE = 3

std_msgs/Header header
StageStamp[] trace
uint8 mode                         # MODE_* constant
uint8 support                      # SUPPORT_* constant (feet loaded and commanded on the floor)

geometry_msgs/Point zmp_ref        # ZMP of the whole-body command (m)
geometry_msgs/Point zmp_desired    # after DCM feedback, clamped into the support polygon (m)
geometry_msgs/Point zmp_measured   # from the foot wrenches (m)
bool zmp_measured_valid
geometry_msgs/Vector3 zmp_error    # zmp_measured - zmp_ref (m)

geometry_msgs/Point com_ref        # COM of the command (m)
geometry_msgs/Point com_measured   # COM estimated from encoders + IMU, feet anchored (m)
geometry_msgs/Point dcm_ref        # com_ref + com_ref_velocity / omega (m)
geometry_msgs/Point dcm_measured   # com_measured + com_velocity / omega (m)
geometry_msgs/Vector3 dcm_error    # dcm_measured - dcm_ref (m)
geometry_msgs/Vector3 com_offset   # COM correction sent to the IK (m)

# Foot (ankle) compliance offsets applied to the sole targets.
geometry_msgs/Vector3 left_foot_rotation_offset_rad   # roll, pitch, yaw about the sole axes (rad)
geometry_msgs/Vector3 right_foot_rotation_offset_rad
float64 left_foot_z_offset_m       # sole height offset from the force-difference control (m)
float64 right_foot_z_offset_m

float64 ik_com_residual_m          # IK COM error after this cycle (m)
float64 ik_feet_residual_m         # largest foot position error after this cycle (m)
float64 compute_time_s             # wall time of this cycle's stabilizer core (s)
uint32 rejected_commands           # whole-body commands rejected since start
uint32 command_misses              # lockstep cycles that used an older command (bounded wait expired)
uint32 stale_holds                 # times the command went stale and the hold posture took over
