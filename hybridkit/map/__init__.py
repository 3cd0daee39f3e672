"""The active Poincare map, its exact linearisation and periodic orbits."""
