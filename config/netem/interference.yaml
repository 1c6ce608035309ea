# Wi-Fi link with radio interference.
# Models thesis Fig 5.6 (§5.3): on top of the nominal link, sporadic stalls
# (other Wi-Fi devices, weather radar, channel switching) delay traffic by up
# to 120 ms. A stall blocks both directions (one shared channel); frames sent
# during it leave at its end, so their delays form a sawtooth up to the stall
# size. Rate: one stall every 20 s on average, 20-120 ms long ("sporadic").
name: interference
description: "nominal + sporadic interference stalls up to 120 ms (thesis Fig 5.6)"
delay_ms:
  forward: 1.0
  reverse: 1.0
jitter_ms: 0.2
distribution: normal
loss_pct: 0.0
bandwidth_mbit: 0.0
spikes:
  rate_hz: 0.05   # mean stalls per second
  min_ms: 20.0
  max_ms: 120.0   # the longest delay the thesis reports
