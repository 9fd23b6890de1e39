"""Priors beyond gaze: known places, step durations, appearance, calibration, self-refinement.

May import perception, grounding.errors, model, segmentation, posterior; never methods.
"""
