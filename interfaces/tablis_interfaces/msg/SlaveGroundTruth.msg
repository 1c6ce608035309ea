# Ground truth of the slave simulation, for evaluation only: no controller may
# subscribe to it (a real robot has no such topic).
uint8 FALL_NONE = 0
uint8 FALL_PELVIS_LOW = 1          # pelvis below the fall height
uint8 FALL_TILT = 2                # torso tilted beyond the fall angle

std_msgs/Header header
geometry_msgs/Pose base_pose       # pelvis (floating-base link) frame in world (m, unit quaternion)
geometry_msgs/Twist base_twist     # pelvis linear (m/s) and angular (rad/s) velocity, world axes
geometry_msgs/Point com            # whole-body centre of mass (m, world)
geometry_msgs/Vector3 com_velocity # (m/s, world)
geometry_msgs/Polygon support_polygon  # hull of the sole polygons of the feet in contact (m, world xy)
float64 zmp_margin_m               # signed distance of the measured ZMP inside support_polygon (m, > 0 inside)
float64 torso_tilt_rad             # angle between the pelvis z axis and world z (rad)
bool fallen                        # latched once a fall is detected
uint8 fall_reason                  # FALL_* constant
float64 fall_time_s                # sim time of the fall (s); 0 while standing
