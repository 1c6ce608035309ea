# What the simulated operator in tablis_sim wants and feels at the grips and
# pedals. Arrays are indexed like limbs.
std_msgs/Header header
string intent                      # name of the running operator intent
string[] limbs                     # "left_hand", "right_hand", "left_foot", "right_foot"
geometry_msgs/Wrench[] felt        # wrench the device applies on the operator, world axes at the grip/pedal (N, N m)
geometry_msgs/Pose[] intent_pose   # where the operator wants each limb (m, unit quaternion)
geometry_msgs/Pose[] device_pose   # where the grip / pedal is (m, unit quaternion)
float64[] position_deviation_m     # |intent - device| position (m)
float64[] rotation_deviation_rad   # angle between intent and device orientation (rad)
