"""Bag -> metrics -> figures -> report."""
