# Operator-motion scenario "walk_forward" (generator walk_forward, src/tablis_teleop/core/operator/scenarios.py).
# Thesis Fig 3.17 (same generator as sway_then_walk): sway, step in place, walk four steps forward.
# The operator stands still for parameters.start_s (default 6 s: the tracker's
# 5 s countdown + 1 s blend) before moving. `params` is the ROS parameter
# layer the orchestrator applies with --scenario walk_forward.
scenario: walk_forward
description: "Thesis Fig 3.17 (same generator as sway_then_walk): sway, step in place, walk four steps forward."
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
      scenario: walk_forward
