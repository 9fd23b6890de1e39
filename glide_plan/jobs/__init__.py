"""Whole jobs behind the commands.

Grounding a demo, fused grounding, simulated demos, corpora, GAIPAT trials.

The top of the library: it may import every part of glide_plan but the CLI.
"""
