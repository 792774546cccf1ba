"""Evaluation: evaluate(), tracks, scoring, the run record, fitting, sweeps, figures."""
