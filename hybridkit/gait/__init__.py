"""Gaits: the multiple-shooting NLP, its solve, gait files and their metrics."""
