"""What a grounding is written as: the grounded-plan file model and its figure.

May import perception and every other grounding subpackage.
"""
