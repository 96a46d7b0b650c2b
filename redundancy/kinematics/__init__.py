"""Kinematics at a configuration: the kinematic state, pseudo-inverses with their damping rule,
and the derivatives of both with respect to q."""
