"""The grounding methods, their registry and the result they return.

Exact, importance sampling and fusion, each with its options. It may import grounding's errors,
model, segmentation, posterior and priors.
"""
