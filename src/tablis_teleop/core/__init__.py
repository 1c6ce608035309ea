"""Pure algorithms: numpy/scipy/pinocchio only; no rclpy, no message packages, no clocks."""
