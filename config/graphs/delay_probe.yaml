# Thesis 5.3 / Fig 5.3: a boundary node between the master and slave systems
# sends time-stamped probes into each side's control process and back. Here
# the two systems are two emulated hosts joined by the Wi-Fi-like link; the
# boundary sits on the master host, so the slave segment crosses the link
# twice and the master segment not at all.
name: delay_probe
description: Delay prober on two emulated hosts (master segment local, slave segment across the link).
clock: realtime
hosts:
  master: {address: 10.231.0.1/24}
  slave: {address: 10.231.0.2/24}
link: {profile: nominal}
nodes:
  # The trust boundary (as in bilateral_two_host): only the probes cross, signed.
  - name: slave_gateway
    executable: tablis_teleop.nodes.link_gateway
    host: slave
    params:
      host: slave
      peer: master
      send: ["/delay/probe/slave/back tablis_interfaces/msg/DelayProbe probe"]
      receive: ["/delay/probe/slave/out tablis_interfaces/msg/DelayProbe probe"]
  - name: master_gateway
    executable: tablis_teleop.nodes.link_gateway
    host: master
    params:
      host: master
      peer: slave
      send: ["/delay/probe/slave/out tablis_interfaces/msg/DelayProbe probe"]
      receive: ["/delay/probe/slave/back tablis_interfaces/msg/DelayProbe probe"]
  - name: master_reflector
    executable: tablis_teleop.nodes.delay_prober
    host: master
    params: {role: reflector, segments: [master]}
  - name: slave_reflector
    executable: tablis_teleop.nodes.delay_prober
    host: slave
    params: {role: reflector, segments: [slave]}
  - name: boundary_prober
    executable: tablis_teleop.nodes.delay_prober
    host: master
    params_files: [config/params/delay_prober.yaml]
    params: {role: boundary, segments: [master, slave], link_segments: [slave]}
    restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
    outputs: [/delay/statistics]
