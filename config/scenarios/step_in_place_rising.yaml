# Operator-motion scenario "step_in_place_rising" (generator step_in_place_rising, src/tablis_teleop/core/operator/scenarios.py).
# Thesis Fig 3.11-3.13: square-wave stepping in place, 0.1 -> 1.0 Hz over 60 s, COM Y +-0.09 m.
# The operator stands still for parameters.start_s (default 6 s: the tracker's
# 5 s countdown + 1 s blend) before moving. `params` is the ROS parameter
# layer the orchestrator applies with --scenario step_in_place_rising.
scenario: step_in_place_rising
description: "Thesis Fig 3.11-3.13: square-wave stepping in place, 0.1 -> 1.0 Hz over 60 s, COM Y +-0.09 m."
duration_s: 68.0
parameters:
  start_frequency_hz: 0.1
  end_frequency_hz: 1.0
  sweep_s: 60.0
  com_amplitude_m: 0.09
  step_height_m: 0.10
  lift_duty: 0.5
  edge_s: 0.02
params:
  operator_tracker:
    ros__parameters:
      source: scenario
      scenario: step_in_place_rising
