# Operator-motion scenario "high_kick" (generator high_kick, src/tablis_teleop/core/operator/scenarios.py).
# Thesis Fig 3.19: weight onto the left foot, right-foot high kick to a board at 0.6 m.
# The operator stands still for parameters.start_s (default 6 s: the tracker's
# 5 s countdown + 1 s blend) before moving. `params` is the ROS parameter
# layer the orchestrator applies with --scenario high_kick.
scenario: high_kick
description: "Thesis Fig 3.19: weight onto the left foot, right-foot high kick to a board at 0.6 m."
duration_s: 12.5
parameters:
  kick_height_m: 0.6
  kick_reach_m: 0.45
  kick_s: 0.35
params:
  operator_tracker:
    ros__parameters:
      source: scenario
      scenario: high_kick
