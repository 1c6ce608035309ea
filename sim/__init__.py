"""PyBullet worlds, robot models, scenes and sim nodes (imports core, never the reverse)."""
