# Operator-motion scenario "spiral_com_step" (generator spiral_com_step, src/tablis_teleop/core/operator/scenarios.py).
# Thesis Fig 3.4: spiral COM input (3 turns to 0.06 m) while the right foot steps 0.2 m forward (weight shifted onto the left foot around the step).
# The operator stands still for parameters.start_s (default 6 s: the tracker's
# 5 s countdown + 1 s blend) before moving. `params` is the ROS parameter
# layer the orchestrator applies with --scenario spiral_com_step.
scenario: spiral_com_step
description: "Thesis Fig 3.4: spiral COM input (3 turns to 0.06 m) while the right foot steps 0.2 m forward (weight shifted onto the left foot around the step)."
duration_s: 21.5
parameters:
  spiral_s: 12.0
  turns: 3.0
  radius_max_m: 0.06
  step_at_s: 5.0
  step_duration_s: 1.2
  step_length_m: 0.20
  step_height_m: 0.05
  weight_shift_s: 0.8
params:
  operator_tracker:
    ros__parameters:
      source: scenario
      scenario: spiral_com_step
