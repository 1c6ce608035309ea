# Nominal Wi-Fi link between the master (operator) and slave (robot) PCs.
# Models the normal operation of thesis Fig 5.4 (§5.3): one Wi-Fi hop, ping
# about 2 ms, small jitter, no loss, no spikes. The 1 ms one-way delay gives
# the ~2 ms round trip; the 0.2 ms jitter (std) is "small" rather than read
# off the figure, whose scatter is dominated by host processing.
# Schema: src/tablis_teleop/core/network/profiles.py (LinkProfile).
name: nominal
description: "one Wi-Fi hop, ping ~2 ms, small jitter (thesis Fig 5.4)"
delay_ms:
  forward: 1.0   # master -> slave, ms
  reverse: 1.0   # slave -> master, ms
jitter_ms: 0.2   # std of the one-way jitter, ms
distribution: normal
loss_pct: 0.0
bandwidth_mbit: 0.0   # 0 = unlimited: our traffic is far below Wi-Fi rates
