# Wrench measured at one limb's force/torque sensor.
geometry_msgs/Wrench local         # in the sensor (sole/hand) frame: force (N), torque (N m)
geometry_msgs/Wrench world         # same wrench expressed in the world frame at the sensor origin
bool in_contact                    # |force| above the contact threshold
