# Nominal Wi-Fi link with one scheduled 2 s outage (issue 8, "Bad input").
# Models a Wi-Fi disassociation: the link is gone for 2 s, every frame in
# both directions is dropped (also those in flight), then it is back as
# nominal. Not a thesis measurement; the thesis asks that the slave hold a
# safe posture and the master's force feedback fade when the link fails.
# Time base: the link's clock. In a lockstep graph (link in sim time) that is
# the run's sim time from t = 0; in a wall-time run (--only-host, realtime
# graphs) seconds of the link emulator's clock from its start, or from the
# last `arm` (stdin command or SIGHUP, see
# src/tablis_teleop/orchestrator/link_emulator.py).
# tc netem cannot schedule an outage: tc_netem.py refuses this profile.
# Schema: src/tablis_teleop/core/network/profiles.py (LinkProfile, Outage).
name: outage_2s
description: "nominal + one 2 s link outage (both directions) 12 s after the start of link time"
delay_ms:
  forward: 1.0
  reverse: 1.0
jitter_ms: 0.2
distribution: normal
loss_pct: 0.0
bandwidth_mbit: 0.0
outages:
  - start_s: 12.0     # s after the emulator start (or the last arm)
    duration_s: 2.0   # wall seconds without any frame
