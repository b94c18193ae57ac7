"""Reading the declarative inputs: vehicles, cycles and maps."""
