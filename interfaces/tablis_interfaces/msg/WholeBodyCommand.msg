# Joint-space command for the slave, produced by ik_smoother (and finalised by
# slave_stabilizer). Arrays are indexed like joint_names.
std_msgs/Header header
StageStamp[] trace
uint32 seq

string[] joint_names
float64[] positions_rad            # joint positions (rad or m for prismatic)
float64[] velocities_radps         # joint velocities (rad/s or m/s)
geometry_msgs/Pose base_pose       # floating-base reference pose in world (m, unit quaternion)
geometry_msgs/Point com_ref        # COM of the smoothed posture (m, world)
geometry_msgs/Point zmp_ref        # ZMP from the smoothed COM's acceleration (m, world, z = floor)
