"""Convex centroidal ground-reaction-force MPC solved with OSQP."""
