# One stage of a message's trip through the pipeline, appended by each node
# that handles it, so a single recording gives the latency of every hop.
# Wall times are CLOCK_REALTIME nanoseconds (the two emulated hosts share a
# clock; on two real machines synchronise them with PTP/NTP before reading
# cross-host hops).
string stage                       # node name, e.g. "balance_assist"
int64 received_wall_ns             # wall time when the input arrived (ns); 0 for sources
int64 published_wall_ns            # wall time when this stage published (ns)
builtin_interfaces/Time sim_stamp  # ROS time of the stage (sim time in lockstep runs)
