# Ideal link: frames are forwarded as soon as the emulator reads them.
# Baseline for comparisons (and for measuring the emulator's own overhead);
# stands for a wired, unloaded connection, below the thesis' ping of 2 ms
# (Fig 5.4). No delay, jitter, loss, stalls or load.
name: ideal
description: "no impairment (baseline)"
delay_ms:
  forward: 0.0
  reverse: 0.0
jitter_ms: 0.0
distribution: none
loss_pct: 0.0
bandwidth_mbit: 0.0
