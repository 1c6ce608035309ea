# Time-stamped packet sent from the boundary node into one side's control
# process and reflected back (thesis 5.3, Fig 5.3).
uint32 seq                         # probe number, per segment
string segment                     # "master" or "slave"
int64 sent_wall_ns                 # wall time at the boundary when sent (ns)
int64 reflected_wall_ns            # wall time when the reflector echoed it (ns); 0 on the way out
int64 returned_wall_ns             # wall time when back at the boundary (ns); 0 until then
string reflected_by                # node name of the reflector; empty on the way out
