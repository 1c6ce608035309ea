"""Pure perception algorithms (see README design section)."""
