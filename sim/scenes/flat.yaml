# Flat floor only: the stand, sway, step and push scenarios.
name: flat
description: Flat floor (z = 0), friction 1.0.
floor: {friction: 1.0}
