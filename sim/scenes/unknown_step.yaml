# Thesis 6.3 (Fig 6.6-6.7): a step the operator does not know about, in front
# of the robot; the slave detects it with the foot force (Fz > 50 N) when the
# swing foot lands on it. Height configurable: scene_parameters
# ["step_height_m=0.1"] (thesis: 0.07 m); step_x_m moves its centre (the
# default puts its front edge at x = 0.35 m, 0.25 m in front of the toes);
# step_y_m and step_width_m make it a step under one foot only (the feet are
# at y = +-0.085 m, soles 0.13 m wide: a 0.6 m wide step at y = 0.3 m is
# under the left foot, 2 cm clear of the right sole).
name: unknown_step
description: Flat floor with a 0.07 m step 0.25 m in front of the robot's toes.
parameters:
  step_height_m: 0.07
  step_x_m: 0.60
  step_y_m: 0.0
  step_width_m: 1.2
floor: {friction: 1.0}
objects:
  - name: step
    role: floor
    parts: [{size_m: [0.5, $step_width_m, $step_height_m]}]
    position_m: [$step_x_m, $step_y_m, 0.0]    # front edge of the soles is at x = 0.105
    on_floor: true
    friction: 1.0
    color_rgba: [0.55, 0.45, 0.35, 1.0]
