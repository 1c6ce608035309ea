# Robot parameter layer for Talos (./bringup_scripts/teleop run --robot talos).
# Sole rectangle from config/robots/talos.yaml (sole_polygons_m): x ±0.105 m,
# y ±0.065 m in the sole frame; BalanceConfig's defaults are JAXON's.
balance_assist:
  ros__parameters:
    balance:
      sole_x_min_m: -0.105
      sole_x_max_m: 0.105
      sole_y_min_m: -0.065
      sole_y_max_m: 0.065
