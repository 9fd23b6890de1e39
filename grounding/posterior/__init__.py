"""The exact plan posterior over P_T.

The merged-state lattice and the symmetry of interchangeable objects.

It may import grounding's errors and model.
"""
