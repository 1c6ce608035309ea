"""Thin rclpy node adapters: params -> config -> core -> publish."""
