# A long, steady link: 150 ms one way in both directions, no jitter, no loss.
# Not a thesis measurement: it checks that a profile's delay is what the
# control loops experience in sim time (issue "Time that tells the truth":
# the tracker's master_sample_age_s median must be 150 ms of sim time).
name: delay_150ms
description: "150 ms one way both directions, no jitter, no loss"
delay_ms:
  forward: 150.0
  reverse: 150.0
jitter_ms: 0.0
distribution: none
loss_pct: 0.0
bandwidth_mbit: 0.0
