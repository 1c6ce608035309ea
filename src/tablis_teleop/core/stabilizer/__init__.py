"""Pure stabilizer algorithms (see README design section)."""
