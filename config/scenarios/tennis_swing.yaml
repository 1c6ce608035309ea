# Operator-motion scenario "tennis_swing" (generator tennis_swing, src/tablis_teleop/core/operator/scenarios.py).
# Thesis Fig 3.18: two fast forehands of the right hand (peak 5 m/s) with torso yaw +-35 deg.
# The operator stands still for parameters.start_s (default 6 s: the tracker's
# 5 s countdown + 1 s blend) before moving. `params` is the ROS parameter
# layer the orchestrator applies with --scenario tennis_swing.
scenario: tennis_swing
description: "Thesis Fig 3.18: two fast forehands of the right hand (peak 5 m/s) with torso yaw +-35 deg."
duration_s: 17.0
parameters:
  swings: 2
  peak_hand_speed_mps: 5.0
  torso_yaw_deg: 35.0
params:
  operator_tracker:
    ros__parameters:
      source: scenario
      scenario: tennis_swing
