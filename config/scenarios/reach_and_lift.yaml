# Operator-motion scenario "reach_and_lift" (generator reach_and_lift, src/tablis_teleop/core/operator/scenarios.py).
# Both hands reach 0.25 m forward and 0.40 m down, lift 0.45 m together, lower and return.
# The operator stands still for parameters.start_s (default 6 s: the tracker's
# 5 s countdown + 1 s blend) before moving. `params` is the ROS parameter
# layer the orchestrator applies with --scenario reach_and_lift.
scenario: reach_and_lift
description: "Both hands reach 0.25 m forward and 0.40 m down, lift 0.45 m together, lower and return."
duration_s: 18.0
parameters:
  reach_forward_m: 0.25
  reach_down_m: 0.40
  lift_height_m: 0.45
params:
  operator_tracker:
    ros__parameters:
      source: scenario
      scenario: reach_and_lift
