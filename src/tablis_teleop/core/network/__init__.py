"""Pure network algorithms (see README design section)."""
