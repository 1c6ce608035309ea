"""Pure kinematics algorithms (see README design section)."""
