# Time-stamped packet sent from the boundary node into one side's control
# process and reflected back (thesis 5.3, Fig 5.3). Every probe carries wall
# times; with the master-slave link in sim time (lockstep runs) it also
# carries the sim times of its path over that link (core/network/sim_probe.py).
uint32 seq                         # probe number, per segment
string segment                     # "master" or "slave"
int64 sent_wall_ns                 # wall time at the boundary when sent (ns)
int64 reflected_wall_ns            # wall time when the reflector echoed it (ns); 0 on the way out
int64 returned_wall_ns             # wall time when back at the boundary (ns); 0 until then
string reflected_by                # node name of the reflector; empty on the way out
bool sim_time                      # true: the *_sim_ns fields below are set
int64 sent_sim_ns                  # boundary's sim time when sent (ns)
int64 due_sim_ns                   # sim time it reaches the segment's side over the link (ns); -1 lost
int64 reflected_sim_ns             # sim time of the reflector's cycle that echoed it (ns); -1 lost
int64 returned_sim_ns              # sim time back at the boundary (ns); -1 lost on the way back
