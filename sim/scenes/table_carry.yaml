# Thesis 6.4: dual-arm carry on RHP4B. A table in front of the robot holding
# the three carried objects of the experiments: a 2.5 kg basket, a 7 kg pallet
# (oscillates under plain bilateral control) and a 6.5 kg truss-like frame.
# Table top at 0.75 m, front edge 0.6 m ahead (Talos' grippers hang down to
# ~0.79 m, 0.5 m ahead); the pallet is straight ahead, the basket left, the truss right.
# A walking carry needs room ahead: table_x_m / objects_x_m move the table and
# what lies on it (e.g. ["table_x_m=5.0", "objects_x_m=4.9"]); humanoid_sim's
# grasp places the grasped object between the hands wherever it was.
name: table_carry
description: Table (top 0.75 m) with a 2.5 kg basket, a 7 kg pallet and a 6.5 kg truss frame.
parameters:
  table_x_m: 0.95
  objects_x_m: 0.85
floor: {friction: 1.0}
objects:
  - name: table
    role: furniture
    position_m: [$table_x_m, 0.0, 0.0]
    on_floor: true
    parts:
      - {size_m: [0.7, 2.4, 0.04], offset_m: [0.0, 0.0, 0.73]}   # top
      - {size_m: [0.05, 0.05, 0.71], offset_m: [-0.3, -1.15, 0.355]}
      - {size_m: [0.05, 0.05, 0.71], offset_m: [-0.3, 1.15, 0.355]}
      - {size_m: [0.05, 0.05, 0.71], offset_m: [0.3, -1.15, 0.355]}
      - {size_m: [0.05, 0.05, 0.71], offset_m: [0.3, 1.15, 0.355]}
    color_rgba: [0.45, 0.32, 0.22, 1.0]
  - name: basket
    role: carry
    mass_kg: 2.5
    position_m: [$objects_x_m, 0.75, 0.751]  # bottom rests on the table top
    parts:
      - {size_m: [0.35, 0.45, 0.01], offset_m: [0.0, 0.0, 0.005]}       # bottom
      - {size_m: [0.01, 0.45, 0.22], offset_m: [-0.17, 0.0, 0.11]}      # walls
      - {size_m: [0.01, 0.45, 0.22], offset_m: [0.17, 0.0, 0.11]}
      - {size_m: [0.35, 0.01, 0.22], offset_m: [0.0, -0.22, 0.11]}
      - {size_m: [0.35, 0.01, 0.22], offset_m: [0.0, 0.22, 0.11]}
      - {size_m: [0.03, 0.02, 0.02], offset_m: [0.0, -0.24, 0.2]}       # handles
      - {size_m: [0.03, 0.02, 0.02], offset_m: [0.0, 0.24, 0.2]}
    friction: 0.8
    color_rgba: [0.8, 0.65, 0.3, 1.0]
  - name: pallet
    role: carry
    mass_kg: 7.0
    position_m: [$objects_x_m, 0.0, 0.751]
    parts:
      - {size_m: [0.5, 0.8, 0.025], offset_m: [0.0, 0.0, 0.1075]}       # deck
      - {size_m: [0.5, 0.08, 0.095], offset_m: [0.0, -0.36, 0.0475]}    # runners
      - {size_m: [0.5, 0.08, 0.095], offset_m: [0.0, 0.0, 0.0475]}
      - {size_m: [0.5, 0.08, 0.095], offset_m: [0.0, 0.36, 0.0475]}
    friction: 0.8
    color_rgba: [0.75, 0.6, 0.4, 1.0]
  - name: truss
    role: carry
    mass_kg: 6.5
    position_m: [$objects_x_m, -0.75, 0.751]
    parts:
      - {size_m: [0.04, 0.6, 0.04], offset_m: [-0.15, 0.0, 0.02]}       # chords
      - {size_m: [0.04, 0.6, 0.04], offset_m: [0.15, 0.0, 0.02]}
      - {size_m: [0.26, 0.04, 0.04], offset_m: [0.0, -0.28, 0.02]}      # end members
      - {size_m: [0.26, 0.04, 0.04], offset_m: [0.0, 0.28, 0.02]}
      - {size_m: [0.26, 0.04, 0.04], offset_m: [0.0, 0.0, 0.02]}        # middle member
      - {size_m: [0.03, 0.32, 0.03], offset_m: [0.0, -0.14, 0.02], rpy_rad: [0.0, 0.0, 0.75]}  # diagonals
      - {size_m: [0.03, 0.32, 0.03], offset_m: [0.0, 0.14, 0.02], rpy_rad: [0.0, 0.0, -0.75]}
    friction: 0.8
    color_rgba: [0.6, 0.6, 0.65, 1.0]
