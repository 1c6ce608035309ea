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
      dcm_margin_m: 0.001
      ccm_margin_m: 0.005
      com_margin_m: 0.01
      # Outer inset: Talos' 0.04 m (its fix for rolling over the outer sole edge while
      # braking a sway) times the G1/Talos sole width (0.06 / 0.13 m); the halved 0.005
      # let the G1 roll over its outer edges in single support (with the other values
      # here: walk_forward fell at 20.1 s instead of 21.35 s).
      safe_inset_outer_m: 0.018
      # Lift lock: JAXON's 0.02 m ZMP depth needs the ZMP within 0.005 m of the middle
      # of the G1's 0.05 m wide safe region, which it never reached: every lift stayed
      # locked and the robot never stepped. A quarter, with a quarter of the hysteresis
      # (walk_forward: both in-place steps and the first 3 forward steps lift; the 4th
      # stays locked).
      swing_lock_margin_m: 0.005
      swing_release_hysteresis_m: 0.0025
      # Step reach from the support sole: JAXON's 0.25 m is less than the G1's own
      # 0.237 m stance plus a 0.144 m scaled step (0.277 m), so every forward step was
      # shortened and pulled 0.02 m inward, under a COM shifted for the full stance
      # (walk_forward, one-process loop: fell at 21.35 s with 0.25 m, 25.25 s with 0.30 m).
      step_reach_max_m: 0.30
operator_tracker:
  ros__parameters:
    tracker:
      # Operator displacement -> robot displacement: Talos' 0.96 (JAXON's waist /
      # the operator's) times the G1/Talos pelvis height in the initial postures
      # (0.764 / 1.019 m), so a 1.7 m operator's 0.25 m step asks the G1 for 0.18 m.
      scale: 0.72
      # Sideways the G1 stands wider than its size says (soles at y = ±0.1185 m, Talos
      # ±0.085 m): 0.72 x the operator's 0.08 m weight shift ends at 0.058 m, half-way to
      # the stance sole (never over it: no lift). 1.25 puts it at 0.10 m, 84 % of the
      # way (Talos: 0.077 of 0.085 m, 90 %); forward and up keep 0.72.
      lateral_scale: 1.25
slave_stabilizer:
  ros__parameters:
    stabilizer:
      # Damping controls divide a force or moment error by D; both errors scale with
      # the weight, so D scales with the mass for the same response (Talos' defaults
      # x 0.35; the models' masses give 33.3 / 90.3 kg = 0.37).
      ankle_damping_nms_per_rad: 17.5
      force_difference_damping_ns_per_m: 3500.0
      foot_horizontal_damping_ns_per_m: 7000.0
      # Lengths on the sole: Talos' values times the G1/Talos sole width (0.06 / 0.13 m).
      # 0.015 m kept the desired ZMP in the middle half of the G1's 0.06 m sole.
      zmp_margin_m: 0.007
      dcm_dead_zone_m: 0.015
