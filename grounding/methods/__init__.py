"""The inference methods (exact, importance sampling, fusion of demonstrations) and their registry.

May import perception, grounding.errors, model, segmentation, posterior and priors.
"""
