"""Energy-management strategies, described by data in the vehicle file."""
