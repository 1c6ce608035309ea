# Cartesian force terms of the master torque composition (thesis Eq 5.1) for
# one limb, each expressed in the world frame at the end effector (N, N m).
string limb                        # "left_hand", "right_hand", "left_foot", "right_foot"
geometry_msgs/Wrench f_slave       # shaped slave wrench
geometry_msgs/Wrench f_react       # virtual-floor reaction
geometry_msgs/Wrench f_avoid       # keeps the feet apart
geometry_msgs/Wrench f_horizon     # keeps the feet level
geometry_msgs/Wrench f_friction    # locks relative foot position in double stance
geometry_msgs/Wrench f_wlimit      # workspace wall push-back
