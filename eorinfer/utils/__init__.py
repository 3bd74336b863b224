"""Small helpers shared by every layer: random numbers, atomic files, provenance."""
