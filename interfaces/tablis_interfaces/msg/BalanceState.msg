# State of the bipedal dynamics assist (thesis ch. 3), world frame, z = floor.
std_msgs/Header header
StageStamp[] trace

geometry_msgs/Point com            # assisted COM position (m)
geometry_msgs/Vector3 com_velocity # assisted COM velocity (m/s)
geometry_msgs/Point dcm            # divergent component of motion p + v/omega (m)
geometry_msgs/Point extended_dcm   # p + v (1/omega + T_d) (m)
geometry_msgs/Point ccm            # convergent component of motion p - v/omega (m)
geometry_msgs/Point zmp_ref        # ZMP of the smoothed command (m)
geometry_msgs/Point zmp_measured   # ZMP from the foot force sensors (m); NaN-free, see zmp_measured_valid
bool zmp_measured_valid            # false when no foot carries load
geometry_msgs/Polygon support_region  # predicted support region, convex hull of both soles (m)

float64 omega_radps                # LIPM natural frequency sqrt(g/h) (rad/s)
float64 landing_delay_s            # T_d = swing height / max landing speed (s)
float64 dcm_margin_m               # signed distance of the extended DCM inside the PSR (m, >0 inside)
float64 ccm_margin_m               # signed distance of the CCM inside the PSR (m, >0 inside)
bool com_velocity_limited          # the COM velocity was reduced this cycle

FootState left_foot
FootState right_foot
uint32 rejected_inputs             # inputs rejected since start (counter)
