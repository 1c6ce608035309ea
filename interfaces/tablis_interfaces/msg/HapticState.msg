# Every term of the TABLIS joint torque (thesis Eq 5.1), for plots.
std_msgs/Header header
StageStamp[] trace
string[] joint_names
float64[] tau_gcomp_nm             # gravity compensation (N m)
float64[] tau_jlimit_nm            # joint-limit push-away (N m)
float64[] tau_refpos_nm            # weak pull to the home pose (N m)
float64[] tau_feedback_nm          # sum of J^T f over the limbs (N m)
float64[] tau_total_nm             # clipped total sent to the motors (N m)
LimbHaptics[] limbs
float64 feedback_age_s             # age of the newest slave feedback (s)
bool feedback_stale                # feedback older than the timeout: f_slave faded to zero
