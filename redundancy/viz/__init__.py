"""Seeing results: matplotlib figures (and, later, meshcat views)."""
