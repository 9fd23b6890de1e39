"""Priors beyond the paper.

Known places, declared attributes, calibration, pick looks, durations, self-refinement.

It may import grounding's errors, model, segmentation and posterior.
"""
