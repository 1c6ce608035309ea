"""Sim-side nodes: humanoid_sim (the slave robot) and scripted_command (a stand-in upstream)."""
