"""Splitting a fixation program into segments.

The segment chain and graph, searching glances, feasibility checks.

It may import grounding's errors and model.
"""
