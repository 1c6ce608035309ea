# Operator-motion scenario "sway_then_walk" (generator sway_then_walk, src/tablis_teleop/core/operator/scenarios.py).
# Thesis Fig 3.17: COM sway, two steps in place, then four steps forward (0.2 m).
# The operator stands still for parameters.start_s (default 6 s: the tracker's
# 5 s countdown + 1 s blend) before moving. `params` is the ROS parameter
# layer the orchestrator applies with --scenario sway_then_walk.
scenario: sway_then_walk
description: "Thesis Fig 3.17: COM sway, two steps in place, then four steps forward (0.2 m)."
duration_s: 26.0
parameters:
  sway_cycles: 2
  sway_period_s: 3.0
  sway_amplitude_m: 0.07
  in_place_steps: 2
  steps: 4
  step_length_m: 0.20
  step_height_m: 0.08
params:
  operator_tracker:
    ros__parameters:
      source: scenario
      scenario: sway_then_walk
