"""Segment boundaries: the segment chain, glances within transitions, bounds to labels/weights.

May import perception, grounding.errors and grounding.model (never a later subpackage).
"""
