"""Solving: the rollout every scheme shares, the shooting on lambda(t0), the cost models, the
joint-limit guard, and the result of a solve."""
