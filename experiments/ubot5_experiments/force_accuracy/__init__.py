"""Pieces of the force-accuracy experiment (thesis 3.3): grid, postures, scoring, reports."""
