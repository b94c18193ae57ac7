"""Physical component models: plain parameters plus vectorised functions, SI units."""
