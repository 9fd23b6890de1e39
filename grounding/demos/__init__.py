"""Simulated demonstrations, demo folders, scoring, and fitting the model to labelled demos.

It may import every grounding part but report.
"""
