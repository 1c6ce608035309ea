"""rclpy nodes of the TABLIS master simulation."""
