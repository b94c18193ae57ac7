"""Simulation over a drive cycle."""
