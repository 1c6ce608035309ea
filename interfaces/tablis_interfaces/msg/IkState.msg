# Diagnostics of one ik_smoother cycle (thesis 3.4). Residuals are evaluated
# at the IK posture (before smoothing), one entry per active constraint.
std_msgs/Header header
StageStamp[] trace
string[] constraint_names           # e.g. "left_foot", "com", "joint_reference"
float64[] position_residual_m       # |p_ref - p| (m); 0 for rotation-only constraints
float64[] rotation_residual_rad     # |log3(R^T R_ref)| (rad); 0 for position-only ones
uint32 iterations                   # LM steps this cycle
bool converged                      # every active task within tolerance
uint32 joints_at_limit              # joints held at a limit in the last step
float64 spline_duration_s           # smoother's common arrival time T (s)
float64 compute_time_s              # wall time of IK + smoother + ZMP reference (s)
uint32 rejected_inputs              # targets rejected since start
