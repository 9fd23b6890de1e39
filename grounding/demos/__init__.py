"""Demonstration folders: the simulator, reading truth, scoring and fitting the model to demos.

May import perception and every grounding subpackage but report.
"""
