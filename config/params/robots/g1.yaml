# Tuned parameters for the Unitree G1 (./bringup_scripts/teleop run --robot g1), on top
# of what the orchestrator derives from config/robots/g1.yaml (the robot's name for
# every node, the balance assist's sole rectangle: x -0.05..0.12 m, y ±0.03 m).
balance_assist:
  ros__parameters:
    balance:
      # BalanceConfig's insets and margins are JAXON's, in metres, for a ~0.14 m wide
      # sole; on the G1's 0.06 m sole they leave no safe region at all (0.06 - 0.03
      # insets - 2 x 0.02 COM margin < 0). Scaled to about half (the G1's sole is 0.43
      # of JAXON's width, 0.74 of its length), keeping their order (DCM < CCM < COM).
      safe_inset_front_m: 0.01
      safe_inset_back_m: 0.005
      safe_inset_inner_m: 0.005
      safe_inset_outer_m: 0.005
      dcm_margin_m: 0.001
      ccm_margin_m: 0.005
      com_margin_m: 0.01
operator_tracker:
  ros__parameters:
    tracker:
      # Operator displacement -> robot displacement: Talos' 0.96 (JAXON's waist /
      # the operator's) times the G1/Talos pelvis height in the initial postures
      # (0.764 / 1.019 m), so a 1.7 m operator's 0.25 m step asks the G1 for 0.18 m.
      scale: 0.72
