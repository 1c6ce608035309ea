# Wi-Fi link under intentional background load (iperf master -> slave).
# Models thesis Fig 5.5 (§5.3): while an iperf bulk transfer runs from the
# master to the slave, the slave-side delay rises, and only while it runs.
# Here: the nominal link plus a load that is on for 10 s of every 20 s
# (first at t = 5 s), adding a standing-queue delay of 8 +- 4 ms master ->
# slave. The thesis text gives no figure for the rise; 8 ms is a typical
# iperf queueing delay on one Wi-Fi hop and visibly above the nominal ~2 ms.
name: loaded
description: "nominal + iperf-like load 10 s of every 20 s, +8 ms master->slave (thesis Fig 5.5)"
delay_ms:
  forward: 1.0
  reverse: 1.0
jitter_ms: 0.2
distribution: normal
loss_pct: 0.0
bandwidth_mbit: 0.0
load:
  period_s: 20.0
  duty: 0.5             # on for 10 s of each period
  start_s: 5.0          # first load phase starts 5 s into the run
  extra_delay_ms: 8.0   # standing queue behind the bulk flow while on
  extra_jitter_ms: 4.0
  direction: forward    # iperf ran master -> slave
