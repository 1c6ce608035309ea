# The master's (TABLIS) end effectors and its virtual-floor odometry (thesis
# 5.6, Fig 5.13-5.15): the input of the TABLIS source of the operator
# tracker. Master frame: the cockpit's base, x forward, y left, z up, z = 0
# the default virtual floor. World: the master frame moved by the odometry.
std_msgs/Header header             # stamp: control cycle (sim time in lockstep); frame_id "tablis_base"
StageStamp[] trace

geometry_msgs/Pose left_hand       # grip frame in the master frame (m, unit quaternion)
geometry_msgs/Pose right_hand
geometry_msgs/Pose left_foot       # pedal sole frame in the master frame (m, unit quaternion)
geometry_msgs/Pose right_foot
geometry_msgs/Twist left_hand_twist   # end-effector velocity, master axes (m/s, rad/s)
geometry_msgs/Twist right_hand_twist
geometry_msgs/Twist left_foot_twist
geometry_msgs/Twist right_foot_twist

geometry_msgs/Pose odometry        # world_T_master: floor-plane translation (m), yaw-only rotation
geometry_msgs/Pose left_hand_world # the end-effector poses mapped through the odometry (m, unit quaternion)
geometry_msgs/Pose right_hand_world
geometry_msgs/Pose left_foot_world
geometry_msgs/Pose right_foot_world
float64 walked_distance_m          # path length travelled by the odometry since start (m)

bool left_foot_contact             # sole on its virtual floor (stance)
bool right_foot_contact
float64 left_floor_force_n         # virtual-floor normal force on the foot (N, >= 0)
float64 right_floor_force_n
float64 left_floor_height_m        # floor height in use under the foot (m, master z)
float64 right_floor_height_m
