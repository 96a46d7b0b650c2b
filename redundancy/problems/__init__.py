"""Benchmark problems: generate feasible-by-construction sets, sweep schemes over them."""
