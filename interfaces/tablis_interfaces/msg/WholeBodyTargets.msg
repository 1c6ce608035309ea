# Operator intent for the whole body, in the world frame of the slave robot.
# Produced by operator_tracker, modified by balance_assist.
uint8 CONTACT_UNKNOWN = 0
uint8 CONTACT_LANDED = 1           # operator foot force above the landing threshold
uint8 CONTACT_LIFTED = 2           # operator foot force below the lift threshold

std_msgs/Header header             # stamp: time of the operator sample; frame_id: "world"
StageStamp[] trace                 # per-stage timestamps, oldest first
uint32 seq                         # increments by one per published sample

geometry_msgs/Pose com             # COM position (m) and waist/COM orientation
geometry_msgs/Pose head            # head pose (m, unit quaternion)
geometry_msgs/Pose left_hand       # hand grip frame (m, unit quaternion)
geometry_msgs/Pose right_hand
geometry_msgs/Pose left_foot       # sole frame (m, unit quaternion)
geometry_msgs/Pose right_foot

float64 left_foot_force_n          # operator's vertical sole force, left (N, >= 0)
float64 right_foot_force_n         # operator's vertical sole force, right (N, >= 0)
uint8 left_contact_intent          # CONTACT_* constant
uint8 right_contact_intent         # CONTACT_* constant
float64 held_s                     # operator input lost this long: the targets are held (s, >= 0;
                                   # 0 while following). balance_assist takes its safe stance
                                   # once it exceeds balance.input_timeout_s
