# The delay prober on one host (loopback): the same nodes as delay_probe.yaml,
# no namespaces, no root needed. Useful as a baseline for the two-host run.
name: delay_probe_local
description: Delay prober on loopback (no emulated link).
clock: realtime
nodes:
  - name: master_reflector
    executable: tablis_teleop.nodes.delay_prober
    params: {role: reflector, segments: [master]}
  - name: slave_reflector
    executable: tablis_teleop.nodes.delay_prober
    params: {role: reflector, segments: [slave]}
  - name: boundary_prober
    executable: tablis_teleop.nodes.delay_prober
    params_files: [config/params/delay_prober.yaml]
    params: {role: boundary, segments: [master, slave]}
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
    outputs: [/delay/statistics]
