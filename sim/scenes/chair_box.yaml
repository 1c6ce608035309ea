# Thesis 6.2 house work (Fig 6.5): push a chair aside with one hand, step into
# the freed space. A light chair-sized box (4 kg, 0.45 x 0.45 x 0.95 m: a
# chair with a high back) stands right in front of the robot (x 0.335..0.785 m,
# 12.5 cm ahead of the knees, which come forward when a foot lifts; y -0.105..0.345 m),
# across the left foot's path;
# its left face is ~4 cm inside the left gripper at home (the gripper's inner
# side, y ~0.39 m), so the left hand, moved forward, down and inward, pushes it
# to the right (the housework intent) and the left foot then steps forward
# where it stood. Its friction 0.15 (x the floor's 1.0) lets it slide instead
# of tipping: pushed at h ~0.9 m it tips only above mu = half width / h = 0.25.
# A static desk stands behind it (x >= 1.2 m).
name: chair_box
description: A light 4 kg chair-sized box in front of the robot, across the left foot's path, and a desk behind it.
parameters: {chair_x_m: 0.56, chair_y_m: 0.12, chair_friction: 0.15}
floor: {friction: 1.0}
objects:
  - name: chair
    role: push
    mass_kg: 4.0
    position_m: [$chair_x_m, $chair_y_m, 0.0]
    on_floor: true
    parts: [{size_m: [0.45, 0.45, 0.95]}]
    friction: $chair_friction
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
