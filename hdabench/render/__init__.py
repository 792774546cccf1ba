"""Rendering: photometry, cast shadows, sensor noise, pinhole cameras, the nadir and
perspective renderers, descent trajectories."""
