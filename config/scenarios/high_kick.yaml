# Operator-motion scenario "high_kick" (generator high_kick, src/tablis_teleop/core/operator/scenarios.py).
# Thesis Fig 3.19: weight onto the left foot, right-foot high kick to a board at 0.6 m.
# The operator stands still for parameters.start_s (default 6 s: the tracker's
# 5 s countdown + 1 s blend) before moving. `params` is the ROS parameter
# layer the orchestrator applies with --scenario high_kick.
scenario: high_kick
description: "Thesis Fig 3.19: weight onto the left foot, right-foot high kick to a board at 0.6 m."
duration_s: 13.5
# A 1.0 s kick (held 0.5 s, retracted in 1.0 s): the slave foot reaches the
# 0.5 m swing-height limit of the assist without a fall. With a human-speed
# 0.35 s kick Talos tips onto its support toe (measured ZMP at the front edge
# for > 40 ms) and the forced landing puts the foot down at ~0.08 m.
parameters:
  kick_height_m: 0.6
  kick_reach_m: 0.45
  kick_s: 1.0
  top_hold_s: 0.5
  retract_s: 1.0
  # Weight onto the middle of the left foot (0.8 of the half stance width),
  # not its outer edge: the assist lifts the right foot only while the ZMP is
  # 0.02 m inside the left foot's safe region (Talos: outer inset 0.04 m).
  com_shift_ratio: 0.8
params:
  operator_tracker:
    ros__parameters:
      source: scenario
      scenario: high_kick
