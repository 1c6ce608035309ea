"""TABLIS, the ride-on exoskeleton cockpit (thesis ch. 4): model, PyBullet world, operator."""
