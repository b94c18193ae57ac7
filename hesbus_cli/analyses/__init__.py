"""Analyses of vehicles and simulation results: energy audit, performance, cycles."""
