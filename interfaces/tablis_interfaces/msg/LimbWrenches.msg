# Wrenches of the four end effectors (slave sensors, or master feedback terms).
std_msgs/Header header
StageStamp[] trace
LimbWrench left_hand
LimbWrench right_hand
LimbWrench left_foot
LimbWrench right_foot
