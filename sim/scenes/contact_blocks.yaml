# Thesis 5.4 (Fig 5.10-5.11): press a hand on a soft block and on a hard block
# and compare the fed-back force. Static pedestals put both block tops at
# 0.74 m, a few cm below Talos' hanging grippers (wrist frames at 0.96 m,
# 0.30 m ahead, 0.45 m to each side; the fingers reach down to ~0.79 m):
# soft block (contact stiffness 3000 N/m, 60 N s/m) under the left hand,
# hard block (rigid contact) under the right hand.
name: contact_blocks
description: Soft block under the left hand, hard block under the right hand (tops at 0.74 m).
parameters:
  soft_stiffness_npm: 3000.0
  soft_damping_nspm: 60.0
floor: {friction: 1.0}
objects:
  - name: soft_block
    role: contact
    position_m: [0.30, 0.45, 0.0]
    on_floor: true
    parts:
      - {size_m: [0.25, 0.25, 0.59], offset_m: [0.0, 0.0, 0.295]}    # pedestal
      - {size_m: [0.20, 0.20, 0.15], offset_m: [0.0, 0.0, 0.665]}    # block
    contact_stiffness_npm: $soft_stiffness_npm
    contact_damping_nspm: $soft_damping_nspm
    color_rgba: [0.9, 0.5, 0.5, 1.0]
  - name: hard_block
    role: contact
    position_m: [0.30, -0.45, 0.0]
    on_floor: true
    parts:
      - {size_m: [0.25, 0.25, 0.59], offset_m: [0.0, 0.0, 0.295]}
      - {size_m: [0.20, 0.20, 0.15], offset_m: [0.0, 0.0, 0.665]}
    color_rgba: [0.4, 0.4, 0.45, 1.0]
