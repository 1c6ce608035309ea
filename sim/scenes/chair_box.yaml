# Thesis 6.2 house work: move a chair away with one hand, step in, reach under
# a desk. A light chair-sized box (4 kg, 0.45 x 0.45 x 0.85 m) stands in front
# of the robot's left hand, a static desk behind it.
name: chair_box
description: A light 4 kg chair-sized box in front-left of the robot and a desk behind it.
floor: {friction: 1.0}
objects:
  - name: chair
    role: push
    mass_kg: 4.0
    position_m: [0.80, 0.35, 0.0]
    on_floor: true
    parts: [{size_m: [0.45, 0.45, 0.85]}]
    friction: 0.4
    color_rgba: [0.3, 0.5, 0.7, 1.0]
  - name: desk
    role: furniture
    position_m: [1.50, 0.0, 0.0]
    on_floor: true
    parts:
      - {size_m: [0.6, 1.2, 0.04], offset_m: [0.0, 0.0, 0.70]}
      - {size_m: [0.05, 0.05, 0.68], offset_m: [-0.27, -0.57, 0.34]}
      - {size_m: [0.05, 0.05, 0.68], offset_m: [-0.27, 0.57, 0.34]}
      - {size_m: [0.05, 0.05, 0.68], offset_m: [0.27, -0.57, 0.34]}
      - {size_m: [0.05, 0.05, 0.68], offset_m: [0.27, 0.57, 0.34]}
    color_rgba: [0.45, 0.32, 0.22, 1.0]
