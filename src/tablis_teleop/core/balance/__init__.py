"""Pure balance algorithms (see README design section)."""
