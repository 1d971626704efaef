"""Simulated sensors for demos and tests."""
