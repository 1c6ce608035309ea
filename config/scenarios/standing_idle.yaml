# Operator-motion scenario "standing_idle" (generator standing_idle, src/tablis_teleop/core/operator/scenarios.py).
# Quiet standing with a 5 mm postural sway (stability when idle).
# The operator stands still for parameters.start_s (default 6 s: the tracker's
# 5 s countdown + 1 s blend) before moving. `params` is the ROS parameter
# layer the orchestrator applies with --scenario standing_idle.
scenario: standing_idle
description: "Quiet standing with a 5 mm postural sway (stability when idle)."
duration_s: 28.0
parameters:
  hold_s: 20.0
  sway_amplitude_m: 0.005
  sway_frequency_hz: 0.2
params:
  operator_tracker:
    ros__parameters:
      source: scenario
      scenario: standing_idle
