# Floor height detected under each slave foot (thesis 6.3, unknown step).
std_msgs/Header header
StageStamp[] trace
float64 left_floor_height_m        # world z of the floor under the left foot (m)
float64 right_floor_height_m       # world z of the floor under the right foot (m)
bool left_detected                 # a new floor height is latched for the left foot
bool right_detected
