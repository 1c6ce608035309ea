# What the slave robot's own sensors report every control period (humanoid_sim
# -> slave_stabilizer, balance_assist, feedback). World frame: x forward,
# y left, z up, z = 0 on the flat floor. No ground truth here (see
# SlaveGroundTruth): everything a real JAXON/Talos could measure itself.
std_msgs/Header header             # stamp: sim time t of the sample (lockstep) or wall time (realtime)
StageStamp[] trace                 # the applied joint command's trace + the sim stage (per-hop latency)

# Joint encoders, in the order of joint_names (every actuated joint, locked ones included).
string[] joint_names
float64[] positions_rad            # joint positions (rad)
float64[] velocities_radps         # joint velocities (rad/s)
float64[] efforts_nm               # applied joint torques after saturation (N m)

# IMU on the pelvis (the robot's floating-base link), an ideal attitude sensor.
geometry_msgs/Quaternion imu_orientation          # pelvis frame -> world (unit quaternion)
geometry_msgs/Vector3 imu_angular_velocity_radps  # in the pelvis frame (rad/s)
geometry_msgs/Vector3 imu_linear_acceleration_mps2  # specific force a - g in the pelvis frame (m/s^2)

# 6-axis force/torque of the four limbs: the wrench the environment exerts on
# the sole (feet) or the hand (wrists), at the sole / hand frame origin;
# in_contact = normal force above the contact threshold (per-foot contact state).
LimbWrench left_hand
LimbWrench right_hand
LimbWrench left_foot
LimbWrench right_foot

geometry_msgs/Point zmp_measured   # ZMP from the two foot wrenches (m, world, z = floor under the loaded feet)
bool zmp_measured_valid            # false when the feet carry less than the contact threshold

uint32 command_timeouts            # lockstep steps taken without the joint command of that step
uint32 rejected_commands           # joint commands rejected by the sim since start
