"""The posterior over plans given the segments, task symmetry, and the Grounding result.

May import perception, grounding.errors, model and segmentation (never priors or methods).
"""
