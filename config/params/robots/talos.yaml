# Tuned parameters for Talos (./bringup_scripts/teleop run --robot talos), on top of
# what the orchestrator derives from config/robots/talos.yaml (the robot's name for
# every node, the balance assist's sole rectangle from its sole polygon).
balance_assist:
  ros__parameters:
    balance:
      # Outer safe-region inset 0.04 m instead of JAXON's 0.01 m [impl]: on the
      # Fig 3.11-3.13 sweep the extended DCM / CCM bounds let the COM sway so far
      # out that braking needs the ZMP within 1 cm of the outer sole edge; the
      # PyBullet Talos with its stabilizer then rolls over that edge at 0.6-0.7 Hz
      # (fell at 42.5 s with 0.01 m, 47.8 s with 0.03 m; never with 0.04 or
      # 0.045 m). 0.045 m also locks every lift of the LPF-only variant: the lift
      # lock (ZMP 0.02 m inside the safe region) then ends 1.4 mm inside the
      # operator's 0.0864 m COM.
      safe_inset_outer_m: 0.04
operator_tracker:
  ros__parameters:
    tablis:
      # With TABLIS as the source: the COM over the stance foot on the robot, Talos'
      # half stance width 0.085 m / (scale 0.96 x TABLIS half stance width 0.17 m)
      # (core/operator/tablis_source.py).
      support_lateral_ratio: 0.52
