"""Closed loops on the full model: runs, the paper's Table 3, basins."""
