# delay_prober defaults for the boundary role (thesis 5.3). Units: Hz, s.
delay_prober:
  ros__parameters:
    probe_rate_hz: 100.0     # per segment; Fig 5.4-5.6 resolve delays at ~10 ms
    stats_period_s: 1.0      # one DelayStatistics per segment per second
    loss_timeout_s: 1.0      # a probe not back within 1 s counts as lost
