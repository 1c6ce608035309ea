"""Benchmark commands: `teleop bench NAME` runs NAME.main(); numbers go in the README."""
