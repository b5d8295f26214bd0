"""Compound collision shapes: convex pieces of the decomposition ∩ cells, and their fit."""
