"""The model graph: components joined by named shafts."""
