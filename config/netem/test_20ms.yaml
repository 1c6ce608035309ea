# Test link: round trip 20 +- 5 ms (mean +- std), for the RTT test in
# tests/system/test_link_emulation.py. Not a thesis measurement; a round
# number ten times the nominal ping of thesis Fig 5.4, large enough that the
# emulator's sub-millisecond overhead stays inside the test's tolerance.
# One-way: 10 ms each way, jitter std 5 / sqrt(2) = 3.536 ms each way, so the
# round-trip std is 5 ms.
name: test_20ms
description: "RTT 20 +- 5 ms, normal jitter (system test)"
delay_ms:
  forward: 10.0
  reverse: 10.0
jitter_ms: 3.536
distribution: normal
loss_pct: 0.0
bandwidth_mbit: 0.0
