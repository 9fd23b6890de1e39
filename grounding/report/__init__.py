"""The grounded plan's file (write and read) and its figures.

The top of grounding: it may import every other grounding part.
"""
